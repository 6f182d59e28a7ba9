"""Route files (strict keys, scenario hash) and the atomic writers (umask, directories, inputs)."""
import json
import os
import stat

import numpy as np
import pytest

from pipeline.core.evaluation import verify_route
from pipeline.core.io import atomic_path, atomic_write_text, check_output_path, umask_mode, write_json
from pipeline.core.routes import PlanResult, RouteError, finish_route, read_route, write_route
from pipeline.core.scenario import scenario_from_dict, scenario_hash


def _route(scenario):
    return finish_route(scenario, "hand", PlanResult(
        np.array([scenario.start, [0.5, 2.0], [2.0, 3.5], scenario.goal], float), "hand"), 0.0)


def test_route_carries_scenario_hash_and_verify_checks_it(scenario, scenario_dict):
    r = _route(scenario)
    assert r["scenario_sha256"] == scenario_hash(scenario) and r["feasible"]
    other = dict(scenario_dict, test_points=[[1.0, 1.0]])
    rep = verify_route(scenario_from_dict(other), r)
    assert "scenario" in rep["violations"] and "different scenario" in rep["checks"]["scenario"]["error"]
    r2 = {k: v for k, v in r.items() if k != "scenario_sha256"}
    rep = verify_route(scenario, r2)
    assert rep["violations"] == ["scenario"] and "no scenario hash" in rep["checks"]["scenario"]["error"]


@pytest.mark.parametrize("mutate,needle", [
    (lambda r: r.pop("path"), "key 'path': missing"),
    (lambda r: r.update(pth=[]), "unknown key 'pth'; did you mean 'path'?"),
    (lambda r: r.update(path="x"), "key 'path': must be a list"),
    (lambda r: r.update(path=[[0, 0, 0]]), "key 'path': must be a list"),
    (lambda r: r.update(measurements=[[0.0, 0.0]] * 3000), "at most"),
    (lambda r: r.update(objective="low"), "key 'objective' = 'low': must be a number"),
])
def test_read_route_rejects_malformed(tmp_path, scenario, mutate, needle):
    r = _route(scenario)
    mutate(r)
    p = tmp_path / "r.json"
    p.write_text(json.dumps(r))
    with pytest.raises(RouteError) as exc:
        read_route(p)
    assert needle in str(exc.value) and str(p) in str(exc.value)


def test_read_route_files(tmp_path):
    with pytest.raises(RouteError, match="is a directory"):
        read_route(tmp_path)
    p = tmp_path / "r.json"
    p.write_bytes(b'{"path": "\xff"}')
    with pytest.raises(RouteError, match="not UTF-8"):
        read_route(p)
    p.write_text("[1, 2]")
    with pytest.raises(RouteError, match="JSON object"):
        read_route(p)


def test_outputs_get_umask_permissions(tmp_path, scenario):
    old = os.umask(0o027)
    try:
        assert umask_mode() == 0o640
        write_route(tmp_path / "r.json", _route(scenario))
        atomic_write_text(tmp_path / "t.txt", "x")
        for f in ("r.json", "t.txt"):
            assert stat.S_IMODE((tmp_path / f).stat().st_mode) == 0o640
    finally:
        os.umask(old)


def test_atomic_write_refuses_directory_and_cleans_up(tmp_path):
    (tmp_path / "d").mkdir()
    with pytest.raises(IsADirectoryError):
        write_json(tmp_path / "d", {})
    with pytest.raises(RuntimeError):
        with atomic_path(tmp_path / "x.json") as tmp:
            tmp.write_text("half")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == [tmp_path / "d"]


def test_check_output_path(tmp_path):
    src = tmp_path / "s.yaml"
    src.write_text("x")
    check_output_path(tmp_path / "new" / "deeper" / "r.json", [src])
    with pytest.raises(IsADirectoryError):
        check_output_path(tmp_path, [])
    with pytest.raises(FileExistsError, match="overwrite the input"):
        check_output_path(src, [src])
    with pytest.raises(FileExistsError):
        check_output_path(tmp_path / "." / "s.yaml", [str(tmp_path / "*.yaml")])
    with pytest.raises(NotADirectoryError):
        check_output_path(src / "r.json", [])
    if os.geteuid() != 0:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        try:
            with pytest.raises(PermissionError):
                check_output_path(ro / "r.json", [])
        finally:
            ro.chmod(0o700)


def test_special_files_never_replaced(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(FileExistsError, match="not a regular file"):
        check_output_path(fifo, [])
    with pytest.raises(FileExistsError, match="not a regular file"):
        write_json(fifo, {})
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    with pytest.raises(FileNotFoundError, match="is empty"):
        check_output_path("", [])


def test_a_symlink_output_is_written_through_and_stays_a_link(tmp_path):
    # before: the rename replaced the link itself with a regular file and left its target as it was
    target, link = tmp_path / "target.json", tmp_path / "link.json"
    target.write_text("old")
    link.symlink_to(target.name)                       # a relative link, as `ln -s target.json link.json`
    check_output_path(link, [])
    write_json(link, {"a": 1})
    assert link.is_symlink() and os.readlink(link) == "target.json"
    assert json.loads(target.read_text()) == {"a": 1}
    (tmp_path / "sub").mkdir()
    dangling = tmp_path / "new.txt"
    dangling.symlink_to(tmp_path / "sub" / "t.txt")    # a link to a new name in an existing directory
    atomic_write_text(dangling, "x")
    assert dangling.is_symlink() and (tmp_path / "sub" / "t.txt").read_text() == "x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.json", "new.txt", "sub", "target.json"]
    assert [p.name for p in (tmp_path / "sub").iterdir()] == ["t.txt"]


def test_a_symlink_to_a_fifo_or_into_a_missing_directory_is_refused(tmp_path):
    fifo, link = tmp_path / "pipe", tmp_path / "l.json"
    os.mkfifo(fifo)
    link.symlink_to(fifo)                              # as /dev/stdout -> /proc/self/fd/1 -> a pipe
    with pytest.raises(FileExistsError, match="--out exists and is a FIFO .*, not a regular file"):
        check_output_path(link, [])
    with pytest.raises(FileExistsError, match="not a regular file"):
        write_json(link, {})
    assert link.is_symlink() and stat.S_ISFIFO(os.stat(fifo).st_mode)
    far = tmp_path / "far.json"
    far.symlink_to(tmp_path / "missing" / "t.json")
    with pytest.raises(FileNotFoundError, match="--out is a symlink to .*missing/t.json, whose directory does not exist"):
        check_output_path(far, [])
    with pytest.raises(FileNotFoundError, match="whose directory does not exist"):
        write_json(far, {})
    assert far.is_symlink() and not (tmp_path / "missing").exists()


def test_out_directory_probed_by_creating_a_file(uncreatable_dir):
    # before: os.access said yes, the check passed and the write failed after the work
    out = uncreatable_dir / "r.json"
    with pytest.raises(OSError, match=r"--out: no file can be created in .*locked .*must be creatable and writable") as exc:
        check_output_path(out, [])
    assert exc.value.filename == str(out)
    assert list(uncreatable_dir.iterdir()) == []


def test_a_failed_write_names_the_output_not_its_temporary_file(uncreatable_dir):
    # before: "Permission denied: .../locked/.r.json.k2j3h4.json" (the temporary file's name)
    out = uncreatable_dir / "r.json"
    with pytest.raises(OSError) as exc:
        write_json(out, {"a": 1})
    assert exc.value.filename == str(out) and "cannot write the output" in str(exc.value)


def test_a_long_output_name_is_written(tmp_path):
    # before: the temporary name (".<name>.<random><suffix>") passed the 255-byte limit of a file
    # name, so a valid 255-byte --out failed after the work: "File name too long: .../.aaaa...json"
    out = tmp_path / ("a" * 250 + ".json")
    check_output_path(out, [])
    write_json(out, {"a": 1})
    assert json.loads(out.read_text()) == {"a": 1} and list(tmp_path.iterdir()) == [out]

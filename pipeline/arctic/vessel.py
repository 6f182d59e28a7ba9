"""The vessel: which sea ice it may enter, the safety buffer around the rest, its speed.

Ice-class table (:data:`ICE_CLASS_LIMITS`): a *simplification* that maps a Polar
Class to one maximum total sea-ice concentration the ship may enter.

Source and caveats. The Polar Classes PC1 (strongest) to PC7 are defined by the
IACS Unified Requirements for Polar Class Ships, UR I1 "Polar Class Descriptions
and Application" (IACS, 2016 rev.), which describe them by ice conditions (PC1:
year-round operation in all polar waters ... PC7: summer/autumn operation in thin
first-year ice, which may include old ice inclusions). Real operational limits are
assessed with IMO's POLARIS (MSC.1/Circ.1519, 2016): a Risk Index Outcome
``RIO = sum_i C_i * RIV_i`` over the ice types present, with class- and
ice-type-specific Risk Index Values, where ``RIO >= 0`` means "normal operation".
POLARIS needs the ice *type* (stage of development) of every cell, which a
concentration raster does not give. The table below therefore assumes the
concentration is first-year ice of the thickest type the class is rated for and
keeps only a concentration threshold: it is this project's illustrative
POLARIS-style simplification, **not** a value published by IACS or IMO, and must
not be used for real navigation decisions.
"""
from __future__ import annotations

from typing import Literal, Optional

from pydantic import Field, model_validator

from ..core.config import Float, StrictModel

__all__ = ["ICE_CLASS_LIMITS", "ICE_CLASS_SOURCE", "IceClass", "VesselParams", "KNOT_KM_H"]

#: Polar Class -> maximum total sea-ice concentration (fraction) the ship may enter
#: (this project's simplification; see the module docstring for the source and caveats).
ICE_CLASS_LIMITS: dict[str, float] = {
    "PC1": 1.0,
    "PC2": 1.0,
    "PC3": 0.9,
    "PC4": 0.9,
    "PC5": 0.8,
    "PC6": 0.7,
    "PC7": 0.6,
}

#: The source statement written next to the limit in metrics and reports.
ICE_CLASS_SOURCE = ("Polar Class per IACS UR I1; concentration limit = simplified POLARIS-style "
                    "threshold (IMO MSC.1/Circ.1519), this project's simplification")

IceClass = Literal["PC1", "PC2", "PC3", "PC4", "PC5", "PC6", "PC7"]

#: One knot in km/h.
KNOT_KM_H = 1.852


class VesselParams(StrictModel):
    """The ``vessel:`` section: the ice the ship may enter, buffer and speed.

    Give ``max_concentration`` (a fraction) or ``ice_class`` (then set
    ``max_concentration: null``); :attr:`concentration_limit` is the one in force.
    """

    #: the highest sea-ice concentration (fraction) the ship may enter; cells above it are no-go.
    max_concentration: Optional[Float] = Field(0.7, ge=0, le=1)
    #: Polar Class (PC1-PC7), mapped to a limit by ICE_CLASS_LIMITS; null: use max_concentration.
    ice_class: Optional[IceClass] = None
    #: safety buffer around no-go ice (km).
    buffer_km: Float = Field(10.0, ge=0, le=500)
    #: cruising speed (knots) for the cruise plan's ETAs.
    speed_knots: Float = Field(12.0, gt=0, le=40)
    #: treat cells of unknown concentration (pole hole, missing data) as no-go.
    unknown_is_nogo: bool = True

    @model_validator(mode="after")
    def _one_limit(self):
        if self.ice_class is not None and self.max_concentration is not None \
                and "max_concentration" in self.model_fields_set:
            raise ValueError("give either max_concentration or ice_class (set max_concentration: null)")
        if self.ice_class is None and self.max_concentration is None:
            raise ValueError("needs max_concentration or ice_class")
        return self

    @property
    def concentration_limit(self) -> float:
        """The maximum concentration the ship may enter (fraction)."""
        if self.ice_class is not None:
            return ICE_CLASS_LIMITS[self.ice_class]
        return float(self.max_concentration)

    def limit_source(self) -> str:
        if self.ice_class is not None:
            return f"{self.ice_class}: {ICE_CLASS_SOURCE}"
        return "vessel.max_concentration"

    def speed_km_h(self) -> float:
        return float(self.speed_knots) * KNOT_KM_H

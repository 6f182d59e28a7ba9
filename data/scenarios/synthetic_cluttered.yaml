# Synthetic cluttered map (paper Sec. 'Comparisons in obstacle-cluttered environments').
# 3.5 x 3.5 m domain, 12 convex obstacles (8 polygons CCW, 4 circles), 11-vertex / 22-edge
# collision-free graph, SE kernel l=0.35 s2=10 noise 0.1, budget 14. The benchmark replaces
# start, goal (graph vertices >= 1 m apart) and the 35 test points per instance seed;
# the values here are instance seed 0, so this file plans as it is.
name: synthetic_cluttered
domain: {xmin: 0.0, xmax: 3.5, ymin: 0.0, ymax: 3.5}
obstacles:
- type: polygon
  vertices:
  - [0.8048, 0.8287]
  - [0.8076, 0.6532]
  - [0.9596, 0.4936]
  - [1.1838, 0.5969]
  - [1.2096, 0.8238]
  - [1.0184, 1.0082]
- type: polygon
  vertices:
  - [2.4951, 0.7847]
  - [2.3388, 0.6028]
  - [2.4134, 0.443]
  - [2.6448, 0.4223]
  - [2.6686, 0.6633]
- type: circle
  center: [0.7, 1.1]
  radius: 0.1696
- type: polygon
  vertices:
  - [1.6993, 1.758]
  - [1.5406, 1.5259]
  - [1.7932, 1.3067]
  - [1.9416, 1.5083]
- type: polygon
  vertices:
  - [3.0787, 1.2859]
  - [2.6837, 1.0657]
  - [2.9897, 0.8986]
- type: circle
  center: [0.7, 2.4]
  radius: 0.191
- type: polygon
  vertices:
  - [1.0332, 1.9465]
  - [1.1249, 1.6673]
  - [1.3681, 1.7089]
  - [1.3829, 2.071]
  - [1.1337, 2.1066]
- type: polygon
  vertices:
  - [2.2425, 2.0452]
  - [2.2528, 1.8009]
  - [2.4999, 1.8189]
  - [2.61, 2.0449]
  - [2.4394, 2.1881]
- type: circle
  center: [2.8, 2.45]
  radius: 0.2001
- type: polygon
  vertices:
  - [0.9027, 2.8521]
  - [1.2216, 2.6693]
  - [1.2759, 3.0292]
- type: polygon
  vertices:
  - [2.3085, 2.9258]
  - [2.3534, 2.6355]
  - [2.653, 2.98]
- type: circle
  center: [1.9, 0.75]
  radius: 0.1509
kernel: {lengthscale: 0.35, variance: 10.0, noise_variance: 0.1}
test_points:
- [0.1434, 0.0578]
- [2.8464, 3.1946]
- [2.1232, 2.5532]
- [1.9027, 3.2728]
- [2.8555, 0.0096]
- [3.0009, 0.1175]
- [3.0211, 1.8951]
- [1.049, 1.4794]
- [0.0991, 0.435]
- [2.3472, 2.2652]
- [2.1538, 1.3429]
- [3.4902, 3.4329]
- [2.3994, 2.2766]
- [2.4096, 1.3612]
- [0.4728, 2.5252]
- [1.8387, 1.0858]
- [1.7004, 3.1132]
- [3.2692, 1.2523]
- [2.0004, 1.1265]
- [2.0801, 1.1827]
- [1.3707, 3.116]
- [0.7951, 2.1812]
- [0.2941, 2.9143]
- [2.7548, 0.8378]
- [3.0677, 0.205]
- [1.1764, 0.526]
- [1.5762, 2.7871]
- [0.8072, 0.1821]
- [1.4159, 0.6948]
- [0.3176, 2.0312]
- [1.0454, 2.352]
- [0.6983, 3.2974]
- [1.2779, 0.3692]
- [2.2019, 3.245]
- [1.5413, 3.3411]
start: [1.75, 2.3]
goal: [3.2, 1.75]
budget: 14.0
n_measurements: 60
crs: null
scale: 1.0
graph:
  vertices:
  - [0.3, 0.3]
  - [1.75, 0.3]
  - [3.2, 0.3]
  - [0.3, 1.75]
  - [1.15, 1.2]
  - [2.35, 1.2]
  - [3.2, 1.75]
  - [1.75, 2.3]
  - [0.3, 3.2]
  - [1.75, 3.2]
  - [3.2, 3.2]
  edges:
  - [7, 9]
  - [3, 4]
  - [5, 6]
  - [1, 4]
  - [4, 5]
  - [0, 4]
  - [2, 5]
  - [4, 7]
  - [5, 7]
  - [0, 1]
  - [0, 3]
  - [2, 6]
  - [8, 9]
  - [1, 2]
  - [3, 8]
  - [6, 10]
  - [9, 10]
  - [7, 8]
  - [1, 3]
  - [1, 6]
  - [6, 9]
  - [5, 9]

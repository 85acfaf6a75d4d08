# Paper Fig. 11 (d): the dense start of fig11_disperse_dt.yaml with partial Delaunay
# neighbourhoods over only the closest robots heard ("adjustable visibility", pdt_knn). Expect
# a dispersal like Fig. 11 (b, c) (covered area several times larger, edges near c = 40 m)
# with a bounded neighbour computation per robot.

seed: 11
duration: 180

# 50 robots packed in a 60 m square, much denser than the spring length c = 40 m (the start
# of Fig. 11 a, shared by the three Fig. 11 files: same seed, same positions).
robots:
  count: 50
  placement:
    kind: uniform
    box: [0, 0, 60, 60]

controller:
  k: 0.25
  c: 40
  kv: 1.0

# Gabriel test over the 6 closest table entries only.
neighbourhood:
  kind: pdt_knn
  knn: 6

# Continuous communication, approximated by a fast ideal radio with a fixed 150 m range
# (at the start every robot hears every other one).
radio:
  range: 150
  rate: 5
  jitter: 0
  loss: 0
  latency: 0

logging:
  interval: 1.0
  packets: false

# Covered area (union of 30 m sensing discs) within a box large enough for the dispersed
# network; the default box (the start padded by c) would cap it at the start's size.
coverage:
  region: [-250, -250, 310, 310]

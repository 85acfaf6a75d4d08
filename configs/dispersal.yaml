# The paper's dispersal scenario with an ideal radio: the baseline against which the embedded
# default (same robots and controller, imperfect radio) is compared.

seed: 0
duration: 120

# 50 robots packed in a 60 m square, much denser than the 40 m spring length.
robots:
  count: 50
  placement:
    kind: uniform
    box: [0, 0, 60, 60]

# The virtual-spring law (paper eq. 4), recomputed at every packet arrival.
controller:
  k: 0.25
  c: 40
  kv: 1.0
  update: on_receive
  hold: zoh

# Partial Delaunay neighbours from each robot's own table, as in the paper.
neighbourhood:
  kind: pdt

# Synchronous beacons, no loss and no latency: only the beacon sampling remains.
radio:
  range: 150
  rate: 5
  jitter: 0
  loss: 0
  latency: 0
  neighbour_timeout: 1.5

logging:
  interval: 0.5
  packets: false

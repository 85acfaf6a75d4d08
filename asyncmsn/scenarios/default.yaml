# The embedded default scenario: the paper's dispersal experiment under a real radio.
# `asyncmsn run` with no CONFIG runs this; copy it as a starting point for your own.

# Root of every random stream (placement, beacon phases, losses, latencies).
seed: 0
# Simulated seconds; long enough for the dense start to spread to spring length.
duration: 120

# 50 robots packed in a 60 m square, much denser than the 40 m spring length, so they disperse.
robots:
  count: 50
  placement:
    kind: uniform
    box: [0, 0, 60, 60]
  dynamics: holonomic

# The virtual-spring law (paper eq. 4), recomputed at every packet and held between packets.
controller:
  enabled: true
  k: 0.25
  c: 40
  kv: 1.0
  update: on_receive
  hold: zoh

# Springs attach to the partial Delaunay neighbours built from each robot's own table.
neighbourhood:
  kind: pdt
  knn: 8

# An imperfect channel: jittered beacons, 10 % loss, a few milliseconds of random latency.
radio:
  range: 150
  rate: 5
  jitter: 0.2
  loss: 0.1
  latency: {kind: uniform, low: 0.001, high: 0.02}
  neighbour_timeout: 1.5

# Sample state and metrics twice a second; per-packet rows are off because they are costly.
logging:
  interval: 0.5
  packets: false

# Unicycle robots dispersing by the spring law: each steers its point ahead (0.5 m in front of
# its axle) along the holonomic command, within its wheel limits (see README, Unicycle robots).

seed: 0
duration: 120

# 20 robots packed in a 40 m square, facing random directions.
robots:
  count: 20
  placement:
    kind: uniform
    box: [0, 0, 40, 40]
  dynamics: unicycle
  unicycle:
    offset: 0.5            # m, axle to the controlled point ahead
    max_forward_speed: 1.5 # m/s
    max_turn_rate: 4.0     # rad/s; with the offset, the point ahead may go 2 m/s
    heading_step: 0.01     # s, longest substep of the heading's integration
    headings: random       # uniform in [-pi, pi) from the heading stream

# The paper's law (eq. 4); the point ahead's speed is capped at min(1.5, 0.5 * 4) = 1.5 m/s.
controller:
  k: 0.25
  c: 40
  kv: 1.0

neighbourhood:
  kind: pdt

radio:
  range: 150
  rate: 5
  jitter: 0.2
  loss: 0.1
  latency: {kind: uniform, low: 0.001, high: 0.02}
  neighbour_timeout: 1.5

logging:
  interval: 0.5

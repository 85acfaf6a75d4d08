# A sweeping formation (the paper's introduction: the network sweeps a larger area along a
# path). Seven robots in a hexagon at spring rest length follow a lawnmower path over a
# 400 m x 120 m field at 4 m/s; every robot evaluates the spring law in the frame moving
# with the reference (controller.reference), so the springs keep the shape while the whole
# group sweeps. metrics.parquet gains swept_area (m², the union of sensing discs over time)
# and formation_error (m, RMS deviation from the shape at the start after the best
# rotation); the summary their final values. See README, "Sweeping formations".

seed: 0
duration: 300

robots:
  count: 7
  placement:
    kind: explicit
    positions:
      [[0, 0], [40, 0], [20, 34.641], [-20, 34.641], [-40, 0], [-20, -34.641], [20, -34.641]]

# predict dead-reckons each neighbour along its reported velocity: under zoh or neighbours a
# moving group sees its neighbours one packet age behind and drags below the reference speed.
controller:
  k: 0.25
  c: 40
  kv: 1.0
  update: on_receive
  hold: predict
  control_rate: 20
  reference:
    waypoints: [[0, 0], [400, 0], [400, 120], [0, 120]]
    speed: 4.0
    gain: 1.0
    start: 5.0

neighbourhood:
  kind: pdt

# A lossy, jittered radio with latency; 60 m reaches the hexagon's 40 m neighbours only.
radio:
  range: 60
  rate: 10
  jitter: 0.2
  loss: 0.1
  latency: {kind: uniform, low: 0.001, high: 0.02}
  neighbour_timeout: 1.0

logging:
  interval: 0.5

# Sensing discs of 30 m; the swept area is rasterised in 0.5 m cells.
coverage:
  region: [-100, -100, 500, 220]
  sensing_radius: 30
  swept_cell: 0.5

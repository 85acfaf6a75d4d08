# A hexagonal patch of 19 robots on the triangular lattice, spacing exactly c = 40 m: a spring
# equilibrium (every edge at its natural length). Synchronous beacons, no latency, no loss,
# and a range that reaches the six lattice neighbours only (40 m) and not the next shell
# (40·√3 ≈ 69 m), so the graph the robots use is the lattice itself (42 edges) and
# asyncmsn.theory describes it exactly. `asyncmsn stability` on this file prints its critical
# beacon rate; tests/test_stability_sim.py perturbs the positions slightly and runs it
# around that rate. logging.interval is kept equal to 1/rate: one sample per beacon round.
seed: 0
duration: 60.0
robots:
  count: 19
  placement:
    kind: explicit
    positions:
      - [-40.0, -69.28203230275508]
      - [0.0, -69.28203230275508]
      - [40.0, -69.28203230275508]
      - [-60.0, -34.64101615137754]
      - [-20.0, -34.64101615137754]
      - [20.0, -34.64101615137754]
      - [60.0, -34.64101615137754]
      - [-80.0, 0.0]
      - [-40.0, 0.0]
      - [0.0, 0.0]
      - [40.0, 0.0]
      - [80.0, 0.0]
      - [-60.0, 34.64101615137754]
      - [-20.0, 34.64101615137754]
      - [20.0, 34.64101615137754]
      - [60.0, 34.64101615137754]
      - [-40.0, 69.28203230275508]
      - [0.0, 69.28203230275508]
      - [40.0, 69.28203230275508]
controller:
  k: 0.25
  c: 40.0
  kv: 1.0
  update: on_receive
  hold: zoh
neighbourhood:
  kind: pdt
radio:
  range: 55.0
  rate: 1.0
  jitter: 0.0
  loss: 0.0
  latency: 0.0
logging:
  interval: 1.0

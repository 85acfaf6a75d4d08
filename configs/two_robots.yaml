# Two robots 10 m apart: the smallest network, where the single spring should relax to its
# natural length c = 40 m. A quick sanity check of the controller and the radio.

seed: 0
duration: 60

# Explicit placement needs count to match the number of rows.
robots:
  count: 2
  placement:
    kind: explicit
    positions:
      - [0, 0]
      - [10, 0]

# Same spring law as the paper; with one neighbour each, the pair is a damped oscillator.
controller:
  k: 0.25
  c: 40
  kv: 1.0

# With two robots every Delaunay variant gives the same single edge; the oracle is simplest.
neighbourhood:
  kind: dt

# An ideal channel, so any deviation from the continuous-time answer comes from sampling alone.
radio:
  range: 150
  rate: 5
  jitter: 0
  loss: 0
  latency: 0

# Fine sampling and per-packet rows are cheap with two robots.
logging:
  interval: 0.1
  packets: true

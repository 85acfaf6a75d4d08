# Paper Fig. 10 (c, d): the start of fig10_congregate_dt.yaml with partial Delaunay (pdt)
# neighbourhoods: each robot uses only the robots its radio hears (150 m). Expect the network
# to contract, less than with dt and more dependent on the start: Delaunay neighbours beyond
# the range are never springs, so long gaps remain (final mean Delaunay edge about 60 m rather
# than c = 40 m) and the network still creeps slowly at the end; the covered area shrinks.

seed: 10
duration: 300

# 50 robots in a 500 m square: the sparse start (shared with fig10_congregate_dt.yaml and
# the Fig. 12 files, same seed so the same positions).
robots:
  count: 50
  placement:
    kind: uniform
    box: [0, 0, 500, 500]

controller:
  k: 0.25
  c: 40
  kv: 1.0

# Partial Delaunay triangulation (Gabriel test) over each robot's own table, as in the paper.
neighbourhood:
  kind: pdt

# Continuous communication, approximated by a fast ideal radio.
radio:
  range: 150
  rate: 5
  jitter: 0
  loss: 0
  latency: 0

logging:
  interval: 1.0
  packets: false

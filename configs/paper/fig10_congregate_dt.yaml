# Paper Fig. 10 (a, b): 50 robots sparsely placed in open space (about 70 m apart, more than
# the spring length c = 40 m) congregate with Delaunay (dt) neighbourhoods. Expect the network
# to contract: the covered area and the hull shrink, the mean edge length falls towards c,
# and the final pattern resembles the dense start of Fig. 11 spread out (Fig. 11 b).

seed: 10
duration: 300

# 50 robots in a 500 m square: the sparse start (shared with fig10_congregate_pdt.yaml and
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

# Global Delaunay triangulation of the true positions (the centralised baseline).
neighbourhood:
  kind: dt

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

# Paper Fig. 9: seven robots placed at random in open space deploy themselves with the
# spring law of eq. (4), k = 0.25, c = 40 m. Expect the Delaunay graph to change shape on the
# way (some robots gain neighbours, some lose them) and every edge to relax towards c: the
# final mean edge length close to 40 m, the energy decaying to rest, the covered area larger
# than at the start.

seed: 9
duration: 90

# Seven robots at random in a 60 m square (closer than c: they spread out).
robots:
  count: 7
  placement:
    kind: uniform
    box: [0, 0, 60, 60]

controller:
  k: 0.25
  c: 40
  kv: 1.0

# The paper's figures assume continuous communication: the global Delaunay graph and a
# fast, ideal radio stand for it.
neighbourhood:
  kind: dt

radio:
  range: 150
  rate: 10
  jitter: 0
  loss: 0
  latency: 0

logging:
  interval: 0.5
  packets: false

# Covered area within a box large enough for the deployed network.
coverage:
  region: [-100, -100, 160, 160]

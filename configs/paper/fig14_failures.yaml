# Paper Fig. 14: a deployment that loses 1, then 2, then 4 robots and reorganises. 30 robots
# disperse from a dense start with partial Delaunay neighbourhoods; robot 3 crashes at 60 s,
# robot 11 at 100 s (2 lost), robots 17 and 24 at 140 s (4 lost). Expect each crash to be
# detected by the neighbour timeout (1.5 s), the crashed robots to leave every neighbour
# table, the survivors' graph to be connected again and the energy to settle after each
# loss. The covered area dips at each loss and hardly comes back: the survivors close the
# hole by drawing together, so the hole's area is lost at the rim instead (measured: 0,
# 177 and 0 m² regained of 1087, 1523 and 2618 m² lost; `asyncmsn reproduce` reports it).

seed: 14
duration: 200

robots:
  count: 30
  placement:
    kind: uniform
    box: [0, 0, 50, 50]

controller:
  k: 0.25
  c: 40
  kv: 1.0

neighbourhood:
  kind: pdt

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

# Covered area within a box large enough for the dispersed network.
coverage:
  region: [-200, -200, 250, 250]

# Crash-stop faults at three times: 1, then 2, then 4 robots lost in all.
faults:
  - kind: crash
    robots: [3]
    at: 60
  - kind: crash
    robots: [11]
    at: 100
  - kind: crash
    robots: [17, 24]
    at: 140

# Paper Fig. 13: twenty robots deploy themselves in a corridor. The corridor's two long walls
# and its end walls are obstacles (Section III-C): every robot adds an eq. (9) link to each
# wall it senses, with the obstacle springs' rest length c_o = 20 m, so the robots keep off
# the walls while their own springs (c = 40 m) spread them along the corridor. The walls
# are physical: nobody leaves the corridor, and every contact is counted (wall_contacts).
# Expect the robots, starting bunched at the left end, to spread along the corridor, all
# inside it, and come to rest there: spreading along a 600 m corridor is slow (the springs
# weaken as they approach c), at rest from about 480 s, hence 600 s.

seed: 13
duration: 600

robots:
  count: 20
  placement:
    kind: uniform
    box: [5, 5, 100, 55]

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

world:
  arena: [0, 0, 600, 60]
  sensing_range: 30
  sensing_rate: 5
  k_obstacle: 0.25
  c_obstacle: 20
  repulsive_only: true

logging:
  interval: 0.5
  packets: false

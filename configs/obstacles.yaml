# Dispersal among obstacles (Section III-C): 30 robots released in a corner of a walled
# 300 x 200 m room that holds a pillar (disc), a crate (polygon) and a thin partition
# (segment). Each robot senses the obstacles within 30 m at 5 Hz and adds an eq. (9) link
# (rest length 15 m, pushing only) to each; walls stop anyone trying to pass through them.
# asyncmsn run configs/obstacles.yaml --out results/obstacles && asyncmsn animate results/obstacles

seed: 3
duration: 120

robots:
  count: 30
  placement:
    kind: uniform
    box: [5, 5, 80, 80]

controller: {k: 0.25, c: 40, kv: 1.0}

neighbourhood: {kind: pdt}

radio:
  range: 120
  rate: 5
  jitter: 0.2
  loss: 0.05
  latency: {kind: uniform, low: 0.001, high: 0.01}

world:
  arena: [0, 0, 300, 200]
  obstacles:
    - {kind: disc, centre: [120, 70], radius: 15}
    - {kind: polygon, vertices: [[200, 120], [250, 120], [250, 160], [215, 170]]}
    - {kind: segment, a: [150, 200], b: [150, 130]}
  sensing_range: 30
  sensing_rate: 5
  k_obstacle: 0.25
  c_obstacle: 15
  repulsive_only: true
  crashed_robots: obstacle

faults:
  - {kind: crash, robots: [4], at: 60}

logging: {interval: 0.5}

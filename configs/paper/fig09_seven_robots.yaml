# Paper Fig. 9 as a study: seven robots placed at random in open space deploy themselves with
# the spring law of eq. (4), k = 0.25, c = 40 m, over 20 random starts, once with the global
# Delaunay graph (dt) and once with the partial Delaunay graph (pdt, the Gabriel test). The
# paper shows one run: every edge relaxes to c while the graph changes shape on the way.
# Expect: with dt the long edges of the convex hull often hold the group at rest in a
# frustrated local minimum (potential energy 12.9 or 86.6 m²/s²); with pdt those edges fail
# the Gabriel test and about 18 of the 20 starts reach energy 0, every edge at c (the
# reference implementation quoted in the brief: 17 or 18 of 20). `asyncmsn reproduce` draws
# one start that dt leaves stuck next to the lattice pdt reaches from the same start, and
# tabulates the starts reaching V ≈ 0 for each kind.
description: Fig. 9, seven robots, dt against pdt over seeds 0-19

base:
  seed: 0
  # Every start is at rest by 62 s (every robot below 0.05 m/s); the rest of the time lets
  # the lattices' energy decay far below the 1e-3 m²/s² that counts as V ≈ 0.
  duration: 150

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

  neighbourhood:
    kind: dt

  # The paper's figures assume continuous communication: a fast, ideal radio stands for it.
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

sweep:
  grid:
    neighbourhood.kind: [dt, pdt]
    seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19]

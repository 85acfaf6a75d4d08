# Paper Fig. 12 (a): the sparse start of Fig. 10 with discrete, asynchronous communication and
# Delaunay (dt) neighbourhoods. Each robot beacons at 1 Hz (jittered) and holds its control
# between packets, about 1.5 times the critical rate of a settled lattice of these springs
# (0.66 Hz, asyncmsn.theory): low enough that the hold matters, high enough to stay stable.
# Expect a final pattern like Fig. 10 (b), reached more slowly and with some overshoot;
# below about 0.66 Hz the deployment goes unstable (analysis/stability_vs_rate.py).

seed: 10
duration: 300

# The start of fig10_congregate_dt.yaml (same box, same seed: same positions).
robots:
  count: 50
  placement:
    kind: uniform
    box: [0, 0, 500, 500]

# Control held between packets (zero-order hold), recomputed at every arrival.
controller:
  k: 0.25
  c: 40
  kv: 1.0
  update: on_receive
  hold: zoh

# Global Delaunay triangulation of the true positions, recomputed at each packet arrival.
neighbourhood:
  kind: dt

# 1 Hz beacons, each period jittered by up to 10 %; a neighbour is dropped after 3 s of silence.
radio:
  range: 150
  rate: 1.0
  jitter: 0.1
  loss: 0
  latency: 0
  neighbour_timeout: 3.0

logging:
  interval: 1.0
  packets: false

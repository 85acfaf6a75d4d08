# The paper's dispersal experiment over a realistic radio: log-distance path loss with
# log-normal shadowing (reception fades out between about 70 m and 145 m instead of a sharp
# disc), short loss bursts on each link, and an IEEE 802.15.4-like CSMA on a shared medium,
# where simultaneous beacons collide. Compare its summary's `packets` and `mac` counts with
# configs/dispersal.yaml (ideal radio).

seed: 0
duration: 120

robots:
  count: 50
  placement:
    kind: uniform
    box: [0, 0, 60, 60]

controller:
  k: 0.25
  c: 40
  kv: 1.0
  update: on_receive
  hold: zoh

neighbourhood:
  kind: pdt

radio:
  # The disc only bounds the search; shadowing decides who hears what (PRR(150 m) ≈ 0.04).
  range: 150
  rate: 5
  jitter: 0.2
  # A copy survives only if every model keeps it.
  loss:
    # PRR(d) = Q((sensitivity − P̄(d)) / σ), P̄(d) = P_t − PL(d0) − 10 η log10(d / d0).
    - kind: shadowing
      tx_power_dbm: 0
      reference_loss_db: 40
      reference_distance: 1
      exponent: 3
      sigma_db: 3
      sensitivity_dbm: -100
    # Bursts: 2 % of copies enter a bad state that lasts 1/r = 2 copies on average.
    - kind: gilbert_elliott
      p: 0.02
      r: 0.5
      loss_good: 0
      loss_bad: 1
  # 32-byte beacons at 250 kbit/s (1.024 ms on the air), unslotted CSMA-CA backoff.
  mac:
    kind: csma
    packet_bytes: 32
    bitrate: 250000
    capture_threshold_db: 6
    # Propagation (< 0.5 µs over 150 m) is negligible next to the airtime, and distinct
    # per-copy delays cost one engine event per copy instead of one per beacon.
    propagation: false
    slot: 0.00032
    min_exponent: 3
    max_exponent: 5
    max_backoffs: 4
    turnaround: 0.000192
  # Receiver processing after the end of reception.
  latency: 0.001
  neighbour_timeout: 1.5

logging:
  interval: 0.5
  packets: false

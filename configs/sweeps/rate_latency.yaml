# Stability of a random dispersal against beacon rate and latency, with loss rising with
# latency (a congested channel is both slower and lossier), two seeds per point:
# 4 rates x 3 (latency, loss) pairs x 2 replications = 24 runs.
#
#   asyncmsn batch configs/sweeps/rate_latency.yaml --out results/rate_latency
#
# Then, in Python: asyncmsn.load_batch("results/rate_latency").summary
base: ../dispersal.yaml
sweep:
  grid:
    radio.rate: [0.5, 1.0, 2.0, 4.0]
  zip:
    - radio.latency: [0.0, 0.1, 0.3]  # seconds; a number is a constant latency
      radio.loss: [0.0, 0.1, 0.3]
  replications: 2

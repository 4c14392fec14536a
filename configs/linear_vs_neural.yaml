# examples/linear_vs_neural.py: ADA-Ridge (closed form) against trained neural maps, with the
# identical rig, signals and rig-scored validation (dissertation chapter 8 future work).
# Reduced from the dissertation's 350-1000 Hz to 100 Hz (section 6.1) so that the default run
# takes a few minutes on 2 cores (1.5 min unloaded). The top level is the setting of `make demo`
# (torchrr/demo.py): APRBS training and validation sets (Table 5.1) and an ISO 8608 class D
# road at 20 m/s (72 km/h), band 0.01-10 cycles/m cut at the Nyquist rate (2.5 cycles/m at
# 100 Hz), ADA-Ridge windows 1-6 s. A case's `overrides` replace top-level keys for that case.
fs: 100.0
dead_time: 1.0                 # s, section 4.1.4; excluded from every MFFE
seed: 0
signals:
  train: {kind: aprbs, duration: 26.3, seed: 0}
  val: {kind: aprbs, duration: 15.9, seed: 1}
  test: {kind: iso8608, duration: 10.0, road_class: D, speed: 20.0, band: [0.01, 2.5], seed: 2}
cases:
  nonlinear:                   # (a) k_NL = 1.28e7 (Table 2.1 default), no noise, no mismatch
    noise: 0.0
    mismatch: 0.0
  illustrative:                # (b) Table 7.14: 5 % noise (eq. 5.25), 10 % mismatch (eqs. 7.1-7.5),
    noise: 5.0                 #     validation and test recorded on the "real-world" rig
    mismatch: 10.0
    overrides:                 # the earlier setting of this case: two training drives, the
      signals:                 # generator's default road, windows 0.5-2 s
        train: {kind: aprbs, duration: 26.3, seed: 0, batch: 2}
        val: {kind: aprbs, duration: 15.9, seed: 10}
        test: {kind: iso8608, duration: 10.0, seed: 20}
      ridge: {window_seconds: [0.5, 1.0, 1.5, 2.0]}
ridge:
  window_seconds: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
  alpha_grid: dissertation     # 30 log-spaced values (section 7.1)
mlp_input:                     # ADA-MLP, "input" loss, at the Ridge window
  hidden: [512]
  activation: gelu
  warm_start: ridge            # linear skip starts at the chosen Ridge solution; or "none"
  train_skip: true             # the skip trains too (frozen: test 2.53 / 3.53 %, worse)
  epochs: 40                   # best checkpoint by val_mffe; 80 epochs pick the same one
  lr: 3.0e-4
  weight_decay: 1.0e-4         # 1e-2 (with lr 1e-4): test 2.72 / 3.51 %, worse
  batch_size: 128
  patience: 10
# Response loss, measured: at the Ridge solution the segment loss is ~0.08 (z-std units), far
# above the whole-signal error, and every trained skip (MLP, lr 1e-5 or 3e-5, 4 epochs) moved
# val spring_defl from 0.74 % to 3.6-7 %; a 7 s burn-in in 14 s segments still gave 2.9 %.
# With the skip frozen at Ridge the conv correction stays within 0.01 % of Ridge.
response:                      # ADA-conv (or ADA-MLP), "response" loss through the rig
  map: conv                    # conv | mlp
  channels: 16
  kernel_size: 9
  layers: 3
  hidden: [512]
  warm_start: ridge
  train_skip: false            # fine-tune the nonlinear part only; a trained skip drifts off
  epochs: 6
  lr: 1.0e-4
  segment_seconds: 8.0
  hop_seconds: 2.0
  burn_in_seconds: 3.0
  batch_size: 4
  patience: 6
quick:                         # --quick: about one minute
  signals:
    train: {kind: aprbs, duration: 12.0, seed: 0, batch: 1}
    val: {kind: aprbs, duration: 8.0, seed: 10}
    test: {kind: iso8608, duration: 6.0, seed: 20}
  fs: 50.0
  ridge: {window_seconds: [1.0, 2.0]}
  mlp_input: {epochs: 5, hidden: [128]}
  response: {epochs: 1, channels: 8, layers: 2, hidden: [128], segment_seconds: 4.0,
             burn_in_seconds: 2.0}

# examples/linear_vs_neural.py: ADA-Ridge (closed form) against trained neural maps, with the
# identical rig, signals and rig-scored validation (dissertation chapter 8 future work).
# Reduced from the dissertation's 350-1000 Hz to 100 Hz (section 6.1) and from the 0.1-12 s
# window grid to a few windows, so that the default run takes about 10 minutes on 2 cores.
fs: 100.0
dead_time: 1.0                 # s, section 4.1.4; excluded from every MFFE
seed: 0
signals:                       # Table 5.1 APRBS sets and an ISO 8608 test road
  train: {kind: aprbs, duration: 26.3, seed: 0, batch: 2}
  val: {kind: aprbs, duration: 15.9, seed: 10}
  test: {kind: iso8608, duration: 10.0, seed: 20}
cases:
  nonlinear:                   # (a) k_NL = 1.28e7 (Table 2.1 default), no noise, no mismatch
    noise: 0.0
    mismatch: 0.0
  illustrative:                # (b) Table 7.14: 5 % noise (eq. 5.25), 10 % mismatch (eqs. 7.1-7.5),
    noise: 5.0                 #     validation and test recorded on the "real-world" rig
    mismatch: 10.0
ridge:
  window_seconds: [0.5, 1.0, 1.5, 2.0]
  alpha_grid: dissertation     # 30 log-spaced values (section 7.1)
mlp_input:                     # ADA-MLP, "input" loss
  hidden: [512]
  activation: gelu
  warm_start: ridge            # linear skip starts at the chosen Ridge solution; or "none"
  epochs: 40
  lr: 3.0e-4
  weight_decay: 1.0e-4
  batch_size: 128
  patience: 10
response:                      # ADA-conv (or ADA-MLP), "response" loss through the rig
  map: conv                    # conv | mlp
  channels: 32
  kernel_size: 9
  layers: 4
  hidden: [512]
  warm_start: ridge
  epochs: 8
  lr: 3.0e-4
  segment_seconds: 4.0
  hop_seconds: 1.0
  burn_in_seconds: 1.0
  batch_size: 8
  patience: 4
quick:                         # --quick: about one minute
  signals:
    train: {kind: aprbs, duration: 12.0, seed: 0, batch: 1}
    val: {kind: aprbs, duration: 8.0, seed: 10}
    test: {kind: iso8608, duration: 6.0, seed: 20}
  fs: 50.0
  ridge: {window_seconds: [1.0, 2.0]}
  mlp_input: {epochs: 5, hidden: [128]}
  response: {epochs: 1, channels: 8, layers: 2, hidden: [128], batch_size: 8}

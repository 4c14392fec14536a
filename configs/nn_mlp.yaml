# ADA-MLP on the nonlinear quarter car (k_NL = 1.28e7, Table 2.1), "input" loss.
# torchrr-train fit --config configs/nn_mlp.yaml
# Reduced from the dissertation's 1 kHz to 100 Hz (section 6.1) so that it trains in minutes
# on two CPU cores.
seed_everything: 0
trainer:
  accelerator: cpu
  max_epochs: 40
  deterministic: true
  log_every_n_steps: 10
  logger:
    class_path: lightning.pytorch.loggers.CSVLogger
    init_args: {save_dir: runs, name: nn_mlp}
  callbacks:
    - class_path: lightning.pytorch.callbacks.EarlyStopping
      init_args: {monitor: val_mffe, mode: min, patience: 10}
checkpoint:
  monitor: val_mffe
  mode: min
model:
  map:
    class_path: torchrr.models.MLP
    init_args:
      in_channels: 2
      out_channels: 1
      hidden: [256]
      activation: gelu
  loss: input
  lr: 1.0e-3
  weight_decay: 1.0e-4
  schedule: cosine
data:
  window_size: 100          # T_w = 1 s at 100 Hz; also sets model.window_size
  rig:
    class_path: torchrr.rig.QuarterCar
    init_args:
      fs: 100.0
      sensors: [sprung_acc, spring_defl]
  train_signal: {kind: aprbs, duration: 26.3, seed: 0, batch: 4}   # Table 5.1
  val_signal: {kind: aprbs, duration: 15.9, seed: 1}
  test_signal: {kind: iso8608, duration: 10.0, seed: 2}
  dead_time: 1.0
  batch_size: 128

# ADA-TemporalConvMap on the nonlinear quarter car, trained on the "response" loss: the
# merged drive of each training segment is run through the differentiable QuarterCar.
# torchrr-train fit --config configs/nn_conv_response.yaml
seed_everything: 0
trainer:
  accelerator: cpu
  max_epochs: 20
  deterministic: true
  log_every_n_steps: 5
  logger:
    class_path: lightning.pytorch.loggers.CSVLogger
    init_args: {save_dir: runs, name: nn_conv_response}
  callbacks:
    - class_path: lightning.pytorch.callbacks.EarlyStopping
      init_args: {monitor: val_mffe, mode: min, patience: 6}
checkpoint:
  monitor: val_mffe
  mode: min
model:
  map:
    class_path: torchrr.models.TemporalConvMap
    init_args:
      in_channels: 2
      out_channels: 1
      channels: 32
      kernel_size: 9
      layers: 4
      linear_skip: true
  loss: response
  burn_in: 100              # 1 s: the segment is simulated from rest
  lr: 1.0e-3
  schedule: cosine
data:
  window_size: 100
  rig:
    class_path: torchrr.rig.QuarterCar
    init_args:
      fs: 100.0
      sensors: [sprung_acc, spring_defl]
  train_signal: {kind: aprbs, duration: 26.3, seed: 0, batch: 4}
  val_signal: {kind: aprbs, duration: 15.9, seed: 1}
  test_signal: {kind: iso8608, duration: 10.0, seed: 2}
  dead_time: 1.0
  segment: 500              # 5 s segments, 1 s apart
  segment_hop: 100
  batch_size: 16

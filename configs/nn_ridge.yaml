# ADA-Ridge fitted in closed form inside the same LightningModule and validation, as the
# linear reference for configs/nn_*.yaml. No optimizer steps: one epoch of one batch fits,
# validates and checkpoints it.
# torchrr-train fit --config configs/nn_ridge.yaml
seed_everything: 0
trainer:
  accelerator: cpu
  max_epochs: 1
  limit_train_batches: 1
  logger:
    class_path: lightning.pytorch.loggers.CSVLogger
    init_args: {save_dir: runs, name: nn_ridge}
checkpoint:
  monitor: val_mffe
  mode: min
model:
  map:
    class_path: torchrr.nn.regressors.Ridge
    init_args: {alpha: 1.0}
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

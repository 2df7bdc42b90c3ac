# `calibformer adapt` (docs/adapt.md): training settings applied over the base checkpoint's own
# config to fine-tune it on one drive of your rig. Only training keys belong here: the model and
# its input are the base checkpoint's (a model.* or input.* key is refused).
train:
  # A sixth of cpu.yaml's rate: the weights start trained and should move little, towards this
  # rig, not away from what they learned.
  lr: 5.0e-5
  warmup_steps: 20
  schedule: cosine
  min_lr_ratio: 0.1
  # Few passes over one drive: at batch 4 a 200-frame drive gives 500 steps, about 70 s at
  # cpu.yaml's 7 samples/s on a 2-core CPU. A drive's frames are few and alike, so longer
  # training memorises them.
  epochs: 10
  val_every_epochs: 1
  checkpoint_every_steps: 100
data:
  # Validation: the last 20 % of the drive's frames (which also train; there is no held-out
  # frame of the drive), at most 32 of them, with the same deviations every time.
  val_fraction: 0.2
  max_val_frames: 32

# Sized to train on a few CPU cores: half the paper's input in each direction (256x128, same
# 1280x384 padding, so the pad/resize geometry matches) and narrower widths. Every module of the
# paper is kept. At stride 8 the correlation window d = 4 spans +-160 px horizontally and
# +-96 px vertically in the padded image (docs/model.md).
base: paper.yaml
input:
  net_width: 256
  net_height: 128
model:
  d_model: 128
  backbone:
    widths: [32, 64, 128, 256]
  dla:
    out_channels: 32
  correlation:
    num_heads: 4
    head_dim: 16
    # Not in the paper, off: the dense block would also see each head's expected displacement
    # and the LiDAR depth per cell. Measured at 60 minutes it did not change the error
    # (docs/model.md "Geometry features"); --set model.correlation.geometry_features=true.
    geometry_features: false
  dense:
    num_layers: 3
    growth_rate: 32
  swin:
    num_heads: 4
  decoder:
    num_layers: 3
    num_heads: 4
    ffn_dim: 512
    pos_hidden: 64
  head:
    hidden_dim: 128
# Training sized for a few CPU cores (the paper's batch 256 x 500 epochs is GPU work): batch 4 and
# a cosine schedule over 60 epochs, which is about 60 minutes on 2 cores for a 240-frame training
# split (6 synthetic sequences x 60 frames; docs/training.md). Scale epochs to your data and time.
train:
  batch_size: 4
  lr: 3.0e-4
  warmup_steps: 100
  epochs: 60
  num_workers: 2
  checkpoint_every_steps: 200
data:
  max_val_frames: 64
# Not in the paper: cross-entropy of the correlation windows against the calibration flow. The
# camera branch starts from scratch here (no ImageNet weights), and without this term the model
# learns only what the LiDAR image alone tells (docs/training.md "Auxiliary matching loss").
loss:
  lambda_match: 1.0

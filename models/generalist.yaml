input:
  pad_width: 1280
  pad_height: 384
  net_width: 256
  net_height: 128
  max_depth_m: 80
model:
  d_model: 128
  encoder: swin
  regressor: transformer
  backbone:
    widths: [32, 64, 128, 256]
    camera_channels: 3
    lidar_channels: 2
  dla:
    upsampling_rate: 4
    out_channels: 32
    deformable_groups: 1
  correlation:
    mode: multi_head
    num_heads: 4
    head_dim: 16
    max_displacement: 4
    geometry_features: false
  dense:
    num_layers: 3
    growth_rate: 32
  swin:
    depth: 2
    num_heads: 4
    window_size: 8
    mlp_ratio: 4
  decoder:
    num_layers: 3
    num_heads: 4
    ffn_dim: 512
    num_queries: 1
    pos_hidden: 64
  head:
    hidden_dim: 128
loss:
  lambda_t: 2
  lambda_r: 1
  lambda_p: 0.5
  smooth_l1_beta: 1
  num_points: 2048
  lambda_match: 1
data:
  max_translation_m: 1
  max_rotation_deg: 10
  sampler: euler
  photometric: true
  brightness: 0.20000000000000001
  contrast: 0.20000000000000001
  saturation: 0.20000000000000001
  val_fraction: 0.10000000000000001
  max_val_frames: 64
train:
  lr: 0.00029999999999999997
  weight_decay: 0
  schedule: cosine
  warmup_steps: 100
  min_lr_ratio: 0.01
  step_epochs: 100
  step_gamma: 0.5
  grad_clip_norm: 10
  batch_size: 4
  epochs: 10
  num_workers: 2
  prefetch: 4
  seed: 0
  amp: false
  val_every_epochs: 1
  checkpoint_every_steps: 200

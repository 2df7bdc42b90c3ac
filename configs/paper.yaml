# CalibFormer as in the paper (Sec. IV-B): input padded to 1280x384 and resized to 512x256,
# upsampling rate 4, correlation window d = 4, 2 Swin blocks, 6 decoder layers.
# Sizes the paper does not give are our defaults (docs/model.md).
input:
  pad_width: 1280
  pad_height: 384
  net_width: 512
  net_height: 256
  max_depth_m: 80.0
model:
  d_model: 256
  encoder: swin
  regressor: transformer
  backbone:
    widths: [64, 128, 256, 512]
    camera_channels: 3
    lidar_channels: 2
  dla:
    upsampling_rate: 4
    out_channels: 64
    deformable_groups: 1
  correlation:
    mode: multi_head
    num_heads: 4
    head_dim: 32
    max_displacement: 4
    geometry_features: false  # ours, not the paper's (docs/model.md "Geometry features")
  dense:
    num_layers: 4
    growth_rate: 64
  swin:
    depth: 2
    num_heads: 8
    window_size: 8
    mlp_ratio: 4.0
  decoder:
    num_layers: 6
    num_heads: 8
    ffn_dim: 1024
    num_queries: 1
    pos_hidden: 128
  head:
    hidden_dim: 256
loss:
  lambda_t: 2.0
  lambda_r: 1.0
  lambda_p: 0.5
  smooth_l1_beta: 1.0
  num_points: 2048
  lambda_match: 0.0  # the auxiliary matching loss is ours, not the paper's (docs/training.md)

# For tests only: every module of the paper, at toy sizes (128x64 input, 16x8 feature map,
# window 4 so both shift directions are exercised).
base: paper.yaml
input:
  net_width: 128
  net_height: 64
model:
  d_model: 32
  backbone:
    widths: [8, 16, 32, 64]
  dla:
    out_channels: 16
  correlation:
    num_heads: 2
    head_dim: 8
    max_displacement: 2
  dense:
    num_layers: 2
    growth_rate: 16
  swin:
    num_heads: 2
    window_size: 4
  decoder:
    num_layers: 2
    num_heads: 2
    ffn_dim: 64
    pos_hidden: 16
  head:
    hidden_dim: 32
loss:
  num_points: 256

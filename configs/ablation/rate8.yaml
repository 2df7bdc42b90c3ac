# Table III upsampling rate 8x (output stride 4).
base: ../paper.yaml
model:
  dla:
    upsampling_rate: 8

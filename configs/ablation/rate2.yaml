# Table III upsampling rate 2x (output stride 16).
base: ../paper.yaml
model:
  dla:
    upsampling_rate: 2

# Table III upsampling rate 1x (output stride 32); Table II "w/o upsampling".
base: ../paper.yaml
model:
  dla:
    upsampling_rate: 1

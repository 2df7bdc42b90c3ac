# Table II "w/o swin transformer encoder": the decoder attends to the dense-conv tokens directly.
base: ../paper.yaml
model:
  encoder: none

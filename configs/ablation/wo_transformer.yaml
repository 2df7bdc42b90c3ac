# Table II "w/o transformer architecture": no encoder, no decoder (and no query branch);
# pooled features through a fully connected layer into the heads. The switch is regressor: mlp,
# which requires encoder: none.
base: ../paper.yaml
model:
  encoder: none
  regressor: mlp

# Table II "w/o multi-head correlation": plain inner product of F_lidar and F_cam, no projections.
base: ../paper.yaml
model:
  correlation:
    mode: dot_product

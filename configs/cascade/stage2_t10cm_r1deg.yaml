# Second stage of the calibration cascade (docs/calibrate.md, LCCNet's multi-range idea): the
# CPU network of cpu.yaml trained for +-10 cm / +-1 deg, the range the first stage leaves, with a
# correlation window sized to it. At stride 8 a cell spans 40 x 24 px of the 1280x384 padded
# image; 1 deg moves distant points by f tan(1 deg) = 13 px and 10 cm moves a point 5 m away by
# 14 px, at most ~1.1 cells vertically together, so d = 2 (+-80 x +-48 px) covers the range with
# margin (4 heads x 5^2 = 100 correlation channels instead of 324).
base: ../cpu.yaml
model:
  correlation:
    max_displacement: 2
data:
  max_translation_m: 0.10
  max_rotation_deg: 1.0

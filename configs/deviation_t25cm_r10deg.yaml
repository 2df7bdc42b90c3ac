# The paper's network for the (+-0.25 m, +-10 deg) setting with a correlation window that covers
# it: 10 deg moves distant points by f tan(10 deg) = 127 px; at stride 8 (20 x 12 px cells) that
# needs d >= 7 horizontally and d >= 11 vertically, so d = 11 (+-220 x +-132 px,
# 4 x 23^2 = 2116 correlation channels).
base: paper.yaml
model:
  correlation:
    max_displacement: 11
data:
  max_translation_m: 0.25
  max_rotation_deg: 10.0

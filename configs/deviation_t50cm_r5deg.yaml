# The paper's network for the (+-0.5 m, +-5 deg) setting with a correlation window that covers
# it: at stride 8 one feature cell is 20 x 12 original px, so d = 6 spans +-120 x +-72 px, more
# than the 63 px that 5 deg of pitch or yaw moves distant points (f ~ 721 px). The paper's own
# d = 4 (configs/paper.yaml) covers only +-48 px vertically (docs/model.md).
base: paper.yaml
model:
  correlation:
    max_displacement: 6
data:
  max_translation_m: 0.5
  max_rotation_deg: 5.0

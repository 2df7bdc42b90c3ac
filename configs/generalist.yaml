# The shipped generalist (models/generalist.pt, docs/models.md): configs/cpu.yaml's network trained
# on domain-randomised synthetic rigs (`calibformer synth --randomise`, docs/synth.md "Domain
# randomisation") for deviations of up to +-1 m / +-10 deg per axis, in at most 2 hours on a
# 2-core CPU. Recipe (docs/training.md "The generalist recipe"):
#   calibformer synth --randomise --sequences 100 --frames 24 --frame-rate-hz 2 --seed 1000 \
#       --out DATA --threads 2
#   calibformer train --config configs/generalist.yaml --data DATA --out runs/generalist \
#       --max-minutes 105 --threads 2 [--resume]
# 79 sequences x 24 frames train (the synthetic preset keeps the last 20 for testing and one for
# validation); 10 epochs of 1896 samples is the cosine schedule's length, about 100 minutes at
# the ~3.2 samples/s this machine gives beside other work (7 samples/s when idle). On a GPU,
# raise train.epochs and the number of sequences.
base: cpu.yaml
train:
  epochs: 10
data:
  max_translation_m: 1.0
  max_rotation_deg: 10.0

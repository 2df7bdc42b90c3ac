# Table II "w/ all modules" = Table III rate 4: the paper config itself.
base: ../paper.yaml

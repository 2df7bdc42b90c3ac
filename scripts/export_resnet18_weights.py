#!/usr/bin/env python3
"""Export torchvision's ImageNet ResNet-18 for `calibformer train --backbone-weights FILE`.

LibTorch 1.13's torch::pickle_load cannot read a top-level OrderedDict, so the state_dict is saved
as a plain dict: torch.save(dict(model.state_dict()), FILE). Keys are torchvision's
(conv1.weight, layer1.0.bn1.running_mean, ..., fc.bias); calibformer ignores fc.*.

Usage: python3 scripts/export_resnet18_weights.py resnet18.pt
"""
import argparse

import torch
import torchvision


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("output", help="file to write")
    args = parser.parse_args()
    try:  # torchvision >= 0.13
        model = torchvision.models.resnet18(weights=torchvision.models.ResNet18_Weights.IMAGENET1K_V1)
    except AttributeError:
        model = torchvision.models.resnet18(pretrained=True)
    torch.save(dict(model.state_dict()), args.output)
    print(f"wrote {len(model.state_dict())} tensors to {args.output}")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Make tests/fixtures/model/resnet18_*.pt: a torchvision ResNet-18 state_dict with random weights
in the export format (a plain dict, see export_resnet18_weights.py), and torchvision's stage
outputs for a fixed input. Run with Debian's python3-torch / python3-torchvision:

    /usr/bin/python3 scripts/make_resnet_fixture.py

A float32 ResNet-18 is 45 MB. To keep the repository lean, every weight tensor is an overlapping
strided view (torch.as_strided) of a small random storage: torch.save writes the storage and the
strides, so the file holds the real key set, shapes and dtype in ~0.4 MB, and different output and
input channels still get different weights.
"""
import os

import torch
import torchvision

OUT = os.path.join(os.path.dirname(__file__), "..", "tests", "fixtures", "model")


def strided_random(shape, gen, scale):
    strides = [5, 3] + [shape[3], 1] if len(shape) == 4 else [3, 1]
    strides = strides[: len(shape)]
    size = 1 + sum((n - 1) * s for n, s in zip(shape, strides))
    storage = torch.randn(size, generator=gen) * scale
    return torch.as_strided(storage, shape, strides)


def main():
    gen = torch.Generator().manual_seed(1234)
    model = torchvision.models.resnet18()
    state = {}
    for name, t in model.state_dict().items():
        if name.endswith("num_batches_tracked"):
            state[name] = torch.tensor(0, dtype=torch.long)
        elif t.dim() >= 2:  # conv and fc weights
            fan_in = t[0].numel()
            state[name] = strided_random(list(t.shape), gen, (2.0 / fan_in) ** 0.5)
        elif name.endswith("running_var"):
            state[name] = 0.5 + torch.rand(t.shape, generator=gen)
        elif name.endswith("weight"):  # BN gamma
            state[name] = 0.5 + torch.rand(t.shape, generator=gen)
        else:  # BN beta, running_mean, fc bias
            state[name] = 0.1 * torch.randn(t.shape, generator=gen)
    model.load_state_dict(state)
    model.eval()
    x = torch.randn(1, 3, 32, 64, generator=gen)
    with torch.no_grad():
        y = model.maxpool(model.relu(model.bn1(model.conv1(x))))
        outputs = {"input": x}
        for i, layer in enumerate([model.layer1, model.layer2, model.layer3, model.layer4]):
            y = layer(y)
            outputs[f"layer{i + 1}"] = y.clone()
    os.makedirs(OUT, exist_ok=True)
    torch.save(state, os.path.join(OUT, "resnet18_random.pt"))
    torch.save(outputs, os.path.join(OUT, "resnet18_outputs.pt"))
    for f in ("resnet18_random.pt", "resnet18_outputs.pt"):
        print(f, os.path.getsize(os.path.join(OUT, f)), "bytes")


if __name__ == "__main__":
    main()

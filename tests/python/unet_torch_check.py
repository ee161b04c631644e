#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# PyTorch side of tests/host/nn/unet_torch_test.cpp. Reads DIR/weights.safetensors and
# DIR/inputs.safetensors (x, keypoints, targets, mask, lr), writes DIR/torch.safetensors with:
#   eval_out (inference forward), train_out (first training forward), loss (3 steps),
#   grad.<name> (gradients of step 1), param.<name> (every tensor after 3 Adam steps).
import sys

import torch

sys.path.insert(0, __import__("os").path.dirname(__file__))
from ness_unet_torch import load_net, masked_loss, read_safetensors, write_safetensors  # noqa: E402


def main(d):
    torch.set_num_threads(2)
    torch.manual_seed(0)
    net = load_net(d + "/weights.safetensors")
    inp = read_safetensors(d + "/inputs.safetensors")
    x, kp, tg, mk = inp["x"], inp["keypoints"], inp["targets"], inp["mask"]
    lr = float(inp["lr"][0])
    out = {}
    net.eval()
    with torch.no_grad():
        out["eval_out"] = net(x)
    net.train()
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    losses = []
    for step in range(3):
        opt.zero_grad()
        y = net(x)
        if step == 0:
            out["train_out"] = y.detach().clone()
        loss = masked_loss(y, kp, tg, mk)
        loss.backward()
        losses.append(float(loss))
        if step == 0:
            for name, p in net.named_parameters():
                out["grad." + name] = p.grad.detach().clone()
        opt.step()
    out["loss"] = torch.tensor(losses, dtype=torch.float32)
    for name, t in net.state_dict().items():
        out["param." + name] = t
    write_safetensors(d + "/torch.safetensors", out)
    print("torch", torch.__version__, "losses", losses)


if __name__ == "__main__":
    main(sys.argv[1])

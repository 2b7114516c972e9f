"""EM*D: encoder E (64x64 levels -> latent 1024), manipulation module M (latent + action -> latent, the
action entering every layer), decoder D (latent -> 64x64). Two heads for D: `depth` regresses levels (the
paper's eq. 4, MSE), `voxel` classifies each cell's level among 32 (the original EM*D one-hot altitude code,
cross-entropy).

Inputs and outputs are in the units tuck uses: grids in levels 0..31, actions (g_x, g_y, r_x, r_y) in grid
cells 0..63. Normalisation is inside the networks, so it is inside the exported ONNX too.
"""

import math

import torch
from torch import nn
import torch.nn.functional as F

GRID = 64
LEVELS = 32
LATENT = 1024
# Fourier features of the action: each coordinate as itself and sin/cos at these frequencies, so the
# fully connected manipulation module can resolve where on the grid a grasp or release lies.
ACTION_FREQS = (1.0, 2.0, 4.0, 8.0)
ACTION_FEATURES = 4 * (1 + 2 * len(ACTION_FREQS))
M_HIDDEN = 512


def action_features(a: torch.Tensor) -> torch.Tensor:
    """a: [B, 4] in cells 0..63 -> [B, ACTION_FEATURES]."""
    u = a * (2.0 / (GRID - 1)) - 1.0
    feats = [u]
    for f in ACTION_FREQS:
        feats.append(torch.sin(u * (f * math.pi)))
        feats.append(torch.cos(u * (f * math.pi)))
    return torch.cat(feats, dim=1)


class Encoder(nn.Module):
    """[B, 64, 64] levels -> [B, 1024]."""

    def __init__(self):
        super().__init__()
        self.net = nn.Sequential(
            nn.Conv2d(2, 32, 4, stride=2, padding=1), nn.ReLU(),   # 32
            nn.Conv2d(32, 48, 3, stride=2, padding=1), nn.ReLU(),  # 16
            nn.Conv2d(48, 64, 3, stride=2, padding=1), nn.ReLU(),  # 8
            nn.Conv2d(64, 64, 3, stride=2, padding=1),             # 4 -> 64*4*4 = 1024
        )

    def forward(self, levels: torch.Tensor) -> torch.Tensor:
        x = levels.unsqueeze(1)
        # Level scaled to 0..1 and quilt presence (level > 0) as two channels.
        x = torch.cat([x * (1.0 / (LEVELS - 1)), (x > 0.5).to(x.dtype)], dim=1)
        return self.net(x).flatten(1)


class Manipulate(nn.Module):
    """(latent [B, 1024], action [B, 4]) -> latent [B, 1024]; the action's features join every layer's input."""

    def __init__(self):
        super().__init__()
        self.l1 = nn.Linear(LATENT + ACTION_FEATURES, M_HIDDEN)
        self.l2 = nn.Linear(M_HIDDEN + ACTION_FEATURES, M_HIDDEN)
        self.l3 = nn.Linear(M_HIDDEN + ACTION_FEATURES, LATENT)

    def forward(self, latent: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        a = action_features(action)
        h = F.relu(self.l1(torch.cat([latent, a], dim=1)))
        h = F.relu(self.l2(torch.cat([h, a], dim=1)))
        # Residual: a manipulation changes part of the state; the rest of the latent carries over.
        return latent + self.l3(torch.cat([h, a], dim=1))


class Decoder(nn.Module):
    """latent [B, 1024] -> depth: levels [B, 64, 64]; voxel: logits [B, 32, 64, 64].

    Upsampling is nearest-neighbour then a 3x3 convolution (ONNX Runtime runs these far faster on a CPU than
    transposed convolutions), and the last doubling to 64x64 is a sub-pixel 1x1 convolution.
    """

    def __init__(self, kind: str):
        super().__init__()
        self.kind = kind
        self.out = 1 if kind == "depth" else LEVELS
        up = lambda: nn.Upsample(scale_factor=2, mode="nearest")  # noqa: E731
        self.net = nn.Sequential(
            up(), nn.Conv2d(64, 48, 3, padding=1), nn.ReLU(),  # 8
            up(), nn.Conv2d(48, 32, 3, padding=1), nn.ReLU(),  # 16
            up(), nn.Conv2d(32, 16, 3, padding=1), nn.ReLU(),  # 32
            nn.Conv2d(16, 4 * self.out, 1),  # 4 sub-pixels of each 32x32 cell
        )

    def raw(self, latent: torch.Tensor) -> torch.Tensor:
        """Before the sub-pixel shuffle: [B, 4 * out, 32, 32], channel c * 4 + (2 * i + j) for output channel c
        at sub-pixel (i, j)."""
        return self.net(latent.view(-1, 64, 4, 4))

    def forward(self, latent: torch.Tensor) -> torch.Tensor:
        y = F.pixel_shuffle(self.raw(latent), 2)
        if self.kind == "depth":
            return y[:, 0] * float(LEVELS - 1)
        return y

    def expected_levels(self, latent: torch.Tensor) -> torch.Tensor:
        """Voxel head -> continuous levels [B, 64, 64]: the expected level under each cell's softmax, taken
        before the sub-pixel shuffle (32x smaller than shuffling the logits first)."""
        y = self.raw(latent)
        b, _, h, w = y.shape
        p = torch.softmax(y.view(b, LEVELS, 4, h, w), dim=1)
        lv = torch.arange(LEVELS, dtype=y.dtype, device=y.device).view(1, LEVELS, 1, 1, 1)
        return F.pixel_shuffle((p * lv).sum(dim=1), 2)[:, 0]


class Emd(nn.Module):
    def __init__(self, kind: str):
        super().__init__()
        assert kind in ("depth", "voxel")
        self.kind = kind
        self.encoder = Encoder()
        self.manipulate = Manipulate()
        self.decoder = Decoder(kind)

    def forward(self, before: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.decoder(self.manipulate(self.encoder(before), action))


def levels_from_logits(logits: torch.Tensor) -> torch.Tensor:
    """Voxel head -> continuous levels: the expected level under the per-cell softmax, [B, 64, 64]."""
    p = torch.softmax(logits, dim=1)
    lv = torch.arange(LEVELS, dtype=logits.dtype, device=logits.device).view(1, LEVELS, 1, 1)
    return (p * lv).sum(dim=1)

"""VRED: a position-velocity GRU encoder-decoder over the 66-DoF state at 20 Hz.

The encoder reads the history (positions and velocities, normalised); the decoder, a GRU
cell started from the encoder state, predicts velocities that are integrated into positions
(residual form). Additive controls delta (one 66-vector per step) enter the integration,
x_{t+1} = x_t + v_t + delta_t, so delta = 0 reproduces the plain network exactly and
gradients flow from a goal on the final state back to every delta and through the network.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn


@dataclass
class VREDConfig:
    state: int = 66
    hidden: int = 256
    history: int = 20      # 1 s at 20 Hz
    horizon: int = 30      # 1.5 s at 20 Hz


class VRED(nn.Module):
    def __init__(self, config: VREDConfig):
        super().__init__()
        self.config = config
        d = config.state
        self.encoder = nn.GRU(2 * d, config.hidden, batch_first=True)
        self.decoder = nn.GRUCell(2 * d, config.hidden)
        self.out = nn.Linear(config.hidden, d)
        # Normalisation statistics (set from the training data, saved with the weights).
        self.register_buffer("pos_mean", torch.zeros(d))
        self.register_buffer("pos_std", torch.ones(d))
        self.register_buffer("vel_std", torch.ones(d))

    def set_normalisation(self, pos_mean, pos_std, vel_std) -> None:
        self.pos_mean.copy_(pos_mean)
        self.pos_std.copy_(pos_std.clamp_min(1e-3))
        self.vel_std.copy_(vel_std.clamp_min(1e-4))

    def _features(self, pos: torch.Tensor, vel: torch.Tensor) -> torch.Tensor:
        return torch.cat([(pos - self.pos_mean) / self.pos_std, vel / self.vel_std], -1)

    def encode(self, history: torch.Tensor) -> torch.Tensor:
        """history (B, H, 66) local states -> decoder start state (B, hidden)."""
        vel = torch.diff(history, dim=1, prepend=history[:, :1])
        _, h = self.encoder(self._features(history, vel))
        return h[0]

    def decode(self, h: torch.Tensor, last: torch.Tensor, last_vel: torch.Tensor,
               delta: torch.Tensor | None = None, steps: int | None = None) -> torch.Tensor:
        """Unroll: (B, hidden), (B, 66), (B, 66), delta (B, T, 66) or None -> states (B, T, 66)."""
        steps = steps or self.config.horizon
        pos, vel = last, last_vel
        out = []
        for t in range(steps):
            h = self.decoder(self._features(pos, vel), h)
            vel = self.out(h) * self.vel_std
            if delta is not None:
                vel = vel + delta[:, t]
            pos = pos + vel
            out.append(pos)
        return torch.stack(out, 1)

    def forward(self, history: torch.Tensor, delta: torch.Tensor | None = None) -> torch.Tensor:
        """history (B, H, 66) -> future (B, horizon, 66)."""
        h = self.encode(history)
        return self.decode(h, history[:, -1], history[:, -1] - history[:, -2], delta)

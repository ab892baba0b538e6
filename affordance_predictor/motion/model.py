"""VRED: a position-velocity GRU encoder-decoder over the 66-DoF state at 20 Hz.

The encoder reads the history (positions and velocities, normalised); the decoder, a GRU
cell started from the encoder state, predicts velocities that are integrated into positions
(residual form). Additive controls delta (one 66-vector per step) enter the integration,
x_{t+1} = x_t + v_t + delta_t, so delta = 0 reproduces the plain network exactly and
gradients flow from a goal on the final state back to every delta and through the network.

The decoder unroll is one TorchScript function (``_unroll``) with the normalisation folded
into the weights: it runs the 30 steps in C++, without the Python interpreter lock, so a
prediction cycle is not slowed by other Python threads of the same process (the node suite
runs several). Training goes through the same function (it is differentiable in every input),
so the online path and the trained network are the same computation.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import List, Optional, Tuple

import torch
from torch import nn


@dataclass
class VREDConfig:
    state: int = 66
    hidden: int = 256
    history: int = 20      # 1 s at 20 Hz
    horizon: int = 30      # 1.5 s at 20 Hz


def _unroll_eager(h: torch.Tensor, pos: torch.Tensor, vel: torch.Tensor, delta: Optional[torch.Tensor],
                  steps: int, w_pos: torch.Tensor, w_vel: torch.Tensor, b_ih: torch.Tensor, w_hh: torch.Tensor,
                  b_hh: torch.Tensor, w_out: torch.Tensor, b_out: torch.Tensor) -> torch.Tensor:
    """GRU-cell decoder on raw positions/velocities (normalisation folded into w_*, b_*)."""
    w_ih = torch.cat([w_pos, w_vel], 1)
    out: List[torch.Tensor] = []
    for t in range(steps):
        h = torch.gru_cell(torch.cat([pos, vel], -1), h, w_ih, w_hh, b_ih, b_hh)
        vel = torch.addmm(b_out, h, w_out.t())
        if delta is not None:
            vel = vel + delta[:, t]
        pos = pos + vel
        out.append(pos)
    return torch.stack(out, 1)


def _unroll_jacobian_eager(h: torch.Tensor, pos: torch.Tensor, vel: torch.Tensor, delta: torch.Tensor, steps: int,
                           seeds: torch.Tensor, w_pos: torch.Tensor, w_vel: torch.Tensor, b_ih: torch.Tensor,
                           w_hh: torch.Tensor, b_hh: torch.Tensor, w_out: torch.Tensor, b_out: torch.Tensor
                           ) -> Tuple[torch.Tensor, torch.Tensor]:
    """One unroll of a single trajectory (h (1, H), pos/vel (1, d), delta (1, T, d)) for
    ``steps`` steps, and the gradients of seeds_i . x_steps with respect to every control:
    (states (1, steps, d), G (m, T, d)) for seeds (m, d). G is zero after ``steps``.

    The backward pass is written out (the adjoint of the GRU cell) instead of taken by
    autograd: the m seeds share one forward pass, and no graph is recorded."""
    hidden = h.shape[1]
    w_ih = torch.cat([w_pos, w_vel], 1)
    d = pos.shape[1]
    hs: List[torch.Tensor] = []
    rs: List[torch.Tensor] = []
    zs: List[torch.Tensor] = []
    ns: List[torch.Tensor] = []
    ghns: List[torch.Tensor] = []
    out: List[torch.Tensor] = []
    for t in range(steps):
        gi = torch.addmm(b_ih, torch.cat([pos, vel], -1), w_ih.t())
        gh = torch.addmm(b_hh, h, w_hh.t())
        r = torch.sigmoid(gi[:, :hidden] + gh[:, :hidden])
        z = torch.sigmoid(gi[:, hidden:2 * hidden] + gh[:, hidden:2 * hidden])
        ghn = gh[:, 2 * hidden:]
        n = torch.tanh(gi[:, 2 * hidden:] + r * ghn)
        hs.append(h)
        rs.append(r)
        zs.append(z)
        ns.append(n)
        ghns.append(ghn)
        h = (1.0 - z) * n + z * h
        vel = torch.addmm(b_out, h, w_out.t()) + delta[:, t]
        pos = pos + vel
        out.append(pos)
    m = seeds.shape[0]
    grad = torch.zeros(m, delta.shape[1], d, dtype=seeds.dtype)
    a_pos = seeds.clone()                                  # adjoint of pos_{t+1}
    a_vel = torch.zeros(m, d, dtype=seeds.dtype)           # of vel_{t+1} through its later use
    a_h = torch.zeros(m, hidden, dtype=seeds.dtype)        # of h_{t+1} through its later use
    for t in range(steps - 1, -1, -1):
        a_v = a_vel + a_pos                                # pos_{t+1} = pos_t + vel_{t+1}
        grad[:, t] = a_v                                   # vel_{t+1} = out(h_{t+1}) + delta_t
        a_hn = a_h + a_v @ w_out                           # through the output layer
        r, z, n, ghn, hp = rs[t], zs[t], ns[t], ghns[t], hs[t]
        a_n = a_hn * (1.0 - z)
        a_z = a_hn * (hp - n)
        a_npre = a_n * (1.0 - n * n)
        a_r = a_npre * ghn
        a_rpre = a_r * r * (1.0 - r)
        a_zpre = a_z * z * (1.0 - z)
        a_gi = torch.cat([a_rpre, a_zpre, a_npre], 1)
        a_gh = torch.cat([a_rpre, a_zpre, a_npre * r], 1)
        a_x = a_gi @ w_ih
        a_h = a_hn * z + a_gh @ w_hh
        a_pos = a_pos + a_x[:, :d]                         # x_t = [pos_t, vel_t]
        a_vel = a_x[:, d:]
    return torch.stack(out, 1), grad


def _script(fn):
    """TorchScript ``fn`` (deprecated in recent PyTorch releases but still the way to run a loop
    of small ops outside the interpreter lock); the plain function where scripting is missing."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            return torch.jit.script(fn)
    except Exception:       # noqa: BLE001 - a PyTorch without TorchScript: same maths, in Python
        return fn


_unroll = _script(_unroll_eager)
_unroll_jacobian = _script(_unroll_jacobian_eager)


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

    def _folded(self):
        """Decoder weights acting on raw positions and velocities: W [(p - m)/s, v/sv] + b =
        W_p p + W_v v + (b - W_p m) with W_p = W[:, :d]/s, W_v = W[:, d:]/sv; the output
        layer is scaled by sv. Built from the parameters at each call, so gradients reach them."""
        d = self.config.state
        w, b = self.decoder.weight_ih, self.decoder.bias_ih
        w_pos, w_vel = w[:, :d] / self.pos_std, w[:, d:] / self.vel_std
        b_ih = b - w_pos @ self.pos_mean
        return (w_pos, w_vel, b_ih, self.decoder.weight_hh, self.decoder.bias_hh,
                self.out.weight * self.vel_std[:, None], self.out.bias * self.vel_std)

    def decode(self, h: torch.Tensor, last: torch.Tensor, last_vel: torch.Tensor,
               delta: torch.Tensor | None = None, steps: int | None = None) -> torch.Tensor:
        """Unroll: (B, hidden), (B, 66), (B, 66), delta (B, T, 66) or None -> states (B, T, 66)."""
        steps = steps or self.config.horizon
        if delta is not None and delta.shape[1] < steps:
            raise ValueError(f"delta has {delta.shape[1]} steps, the unroll needs {steps}")
        return _unroll(h, last, last_vel, delta, steps, *self._folded())

    @torch.no_grad()
    def decode_jacobian(self, h: torch.Tensor, last: torch.Tensor, last_vel: torch.Tensor, delta: torch.Tensor,
                        steps: int, seeds: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One unroll (batch 1) and d(seeds_i . x_steps)/d delta for each row of seeds (m, 66):
        states (1, steps, 66) and G (m, T, 66)."""
        if delta.shape[1] < steps:
            raise ValueError(f"delta has {delta.shape[1]} steps, the unroll needs {steps}")
        return _unroll_jacobian(h, last, last_vel, delta, steps, seeds, *self._folded())

    def forward(self, history: torch.Tensor, delta: torch.Tensor | None = None) -> torch.Tensor:
        """history (B, H, 66) -> future (B, horizon, 66)."""
        h = self.encode(history)
        return self.decode(h, history[:, -1], history[:, -1] - history[:, -2], delta)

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

Passes that need no autograd (the goal solver's, and every prediction) run the same maths as C
loops where they were built (``kernels.py``, ``_kernels.c``): about 2.5 times faster a pass.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import List, Optional, Tuple

import torch
from torch import nn

from . import kernels


@dataclass
class VREDConfig:
    state: int = 66
    hidden: int = 256
    history: int = 20      # 1 s at 20 Hz
    horizon: int = 30      # 1.5 s at 20 Hz


def _unroll_eager(h: torch.Tensor, pos: torch.Tensor, vel: torch.Tensor, delta: Optional[torch.Tensor],
                  steps: int, w_ih: torch.Tensor, b_ih: torch.Tensor, w_hh: torch.Tensor,
                  b_hh: torch.Tensor, w_out: torch.Tensor, b_out: torch.Tensor) -> torch.Tensor:
    """GRU-cell decoder on raw positions/velocities (normalisation folded into w_*, b_*)."""
    out: List[torch.Tensor] = []
    for t in range(steps):
        h = torch.gru_cell(torch.cat([pos, vel], -1), h, w_ih, w_hh, b_ih, b_hh)
        vel = torch.addmm(b_out, h, w_out.t())
        if delta is not None:
            vel = vel + delta[:, t]
        pos = pos + vel
        out.append(pos)
    return torch.stack(out, 1)


def _unroll_taped_eager(h: torch.Tensor, pos: torch.Tensor, vel: torch.Tensor, delta: torch.Tensor, steps: int,
                        w_ih: torch.Tensor, b_ih: torch.Tensor, w_hh: torch.Tensor,
                        b_hh: torch.Tensor, w_out: torch.Tensor, b_out: torch.Tensor
                        ) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """``_unroll`` (h (B, H), pos/vel (B, d), delta (B, T, d)) that also keeps what the adjoint
    of each trajectory needs: states (B, steps, d), the cell inputs (B, steps, 2d) and the
    hidden states entering each step (B, steps, H)."""
    xs: List[torch.Tensor] = []
    hs: List[torch.Tensor] = []
    out: List[torch.Tensor] = []
    for t in range(steps):
        x = torch.cat([pos, vel], -1)
        xs.append(x)
        hs.append(h)
        h = torch.gru_cell(x, h, w_ih, w_hh, b_ih, b_hh)
        vel = torch.addmm(b_out, h, w_out.t()) + delta[:, t]
        pos = pos + vel
        out.append(pos)
    return torch.stack(out, 1), torch.stack(xs, 1), torch.stack(hs, 1)


def _adjoint_eager(xs: torch.Tensor, hp: torch.Tensor, seeds: torch.Tensor, horizon: int, w_ih: torch.Tensor,
                   b_ih: torch.Tensor, w_hh: torch.Tensor, b_hh: torch.Tensor,
                   w_out: torch.Tensor, b_out: torch.Tensor) -> torch.Tensor:
    """The gradients of seeds_i . x_steps (seeds (m, d)) with respect to every control of the
    taped unroll (``_unroll_taped``): G (m, horizon, d), zero after its ``steps`` steps.

    The backward pass is written out (the adjoint of the GRU cell) instead of taken by
    autograd: the m seeds share one pass, and no graph is recorded. The gate values are
    recomputed from the tape for all steps at once and folded into per-step coefficients, so
    the sequential loop is a few small operations per step."""
    hidden = hp.shape[1]
    steps = hp.shape[0]
    d = w_out.shape[0]
    gi = torch.addmm(b_ih, xs, w_ih.t())
    gh = torch.addmm(b_hh, hp, w_hh.t())
    r = torch.sigmoid(gi[:, :hidden] + gh[:, :hidden])
    z = torch.sigmoid(gi[:, hidden:2 * hidden] + gh[:, hidden:2 * hidden])
    ghn = gh[:, 2 * hidden:]
    n = torch.tanh(gi[:, 2 * hidden:] + r * ghn)
    # h' = (1 - z) n + z h, n = tanh(gi_n + r gh_n). With a the adjoint of h', the adjoints of
    # the gate pre-activations are a * c_n, a * c_r, a * c_z.
    c_n = (1.0 - z) * (1.0 - n * n)
    c_r = c_n * ghn * r * (1.0 - r)
    c_z = (hp - n) * z * (1.0 - z)
    c_gi = torch.stack([c_r, c_z, c_n], 1)                 # per step and gate: d gi / d h' (diagonal)
    c_gh = torch.stack([c_r, c_z, c_n * r], 1)             # per step and gate: d gh / d h'
    m = seeds.shape[0]
    grads: List[torch.Tensor] = []
    a_pos = seeds.clone()                                  # adjoint of pos_{t+1}
    a_vel = torch.zeros(m, d, dtype=seeds.dtype)           # of vel_{t+1} through its later use
    a_h = torch.zeros(m, hidden, dtype=seeds.dtype)        # of h_{t+1} through its later use
    for t in range(steps - 1, -1, -1):
        a_v = a_vel + a_pos                                # pos_{t+1} = pos_t + vel_{t+1}
        grads.append(a_v)                                  # vel_{t+1} = out(h_{t+1}) + delta_t
        a_hn = torch.addmm(a_h, a_v, w_out)                # through the output layer
        a3 = a_hn.unsqueeze(1)                             # (m, 1, H): the same adjoint for the 3 gates
        a_x = torch.mm((a3 * c_gi[t]).reshape(m, 3 * hidden), w_ih)
        a_h = torch.addmm(a_hn * z[t], (a3 * c_gh[t]).reshape(m, 3 * hidden), w_hh)
        a_pos = a_pos + a_x[:, :d]                         # x_t = [pos_t, vel_t]
        a_vel = a_x[:, d:]
    grads.reverse()
    grad = torch.stack(grads, 1)
    if steps < horizon:
        grad = torch.cat([grad, torch.zeros(m, horizon - steps, d, dtype=seeds.dtype)], 1)
    return grad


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
_unroll_taped = _script(_unroll_taped_eager)
_adjoint = _script(_adjoint_eager)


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
        features = self._features(history, vel)
        c = None if self._differentiating(features) else self._kernels()
        if c is not None:
            return c.encode(features)
        _, h = self.encoder(features)
        return h[0]

    def _differentiating(self, *inputs) -> bool:
        """Whether autograd must see this pass: training, or an input that needs gradients."""
        return torch.is_grad_enabled() and (any(p.requires_grad for p in self.parameters())
                                            or any(t is not None and t.requires_grad for t in inputs))

    def _kernels(self):
        """The C loops for the present weights (``kernels.py``), rebuilt when a weight changes;
        None where they are not built."""
        if not kernels.available():
            return None
        e = self.encoder
        half = kernels.half()
        return self._cached("_c_kernels16" if half else "_c_kernels", None,
                            lambda: kernels.Kernels(self._kernel_weights(), (e.weight_ih_l0, e.bias_ih_l0,
                                                                             e.weight_hh_l0, e.bias_hh_l0), half))

    def _kernel_weights(self):
        """The decoder as the C loops take it: the input weights and bias as trained, with the
        input normalisation as a shift and scale of [pos, vel] (not folded into the weights, so
        that float16 weights act on normalised inputs), the recurrent weights and bias, and the
        output layer with the velocity scale folded in."""
        d = self.config.state
        shift = torch.cat([self.pos_mean, torch.zeros(d)])
        scale = torch.cat([1.0 / self.pos_std, 1.0 / self.vel_std])
        return (self.decoder.weight_ih, self.decoder.bias_ih, shift, scale, self.decoder.weight_hh,
                self.decoder.bias_hh, self.out.weight * self.vel_std[:, None], self.out.bias * self.vel_std)

    def _weights_key(self) -> tuple:
        """Where every weight and buffer lies and how often it was written: changes whenever one
        does (an optimiser step, ``load_state_dict``, a new Parameter). Read from the modules'
        own tables, which costs a fifth of ``parameters()`` (it is asked on every pass)."""
        return tuple((t.data_ptr(), t._version) for mod in (self, self.encoder, self.decoder, self.out)
                     for t in (*mod._parameters.values(), *mod._buffers.values()) if t is not None)

    def _cached(self, name: str, tensors, build):
        """``build()`` without gradients, kept under ``name`` until one of ``tensors`` changes
        (the solver's passes run several times a cycle on the same weights); ``tensors`` None
        means every weight and buffer (``_weights_key``)."""
        key = self._weights_key() if tensors is None else tuple((t.data_ptr(), t._version) for t in tensors)
        cached = getattr(self, name, None)
        if cached is None or cached[0] != key:
            with torch.no_grad():
                cached = (key, build())
            setattr(self, name, cached)
        return cached[1]

    def _folded(self):
        """Decoder weights acting on raw positions and velocities: W [(p - m)/s, v/sv] + b =
        W_p p + W_v v + (b - W_p m) with W_p = W[:, :d]/s, W_v = W[:, d:]/sv; the output
        layer is scaled by sv. Returns [W_p W_v], the input bias, the recurrent weights and bias,
        and the output weights and bias. Built from the parameters at each call, so gradients
        reach them."""
        d = self.config.state
        w, b = self.decoder.weight_ih, self.decoder.bias_ih
        w_pos, w_vel = w[:, :d] / self.pos_std, w[:, d:] / self.vel_std
        b_ih = b - w_pos @ self.pos_mean
        return (torch.cat([w_pos, w_vel], 1), b_ih, self.decoder.weight_hh, self.decoder.bias_hh,
                self.out.weight * self.vel_std[:, None], self.out.bias * self.vel_std)

    def _folded_frozen(self):
        """``_folded`` without gradients, kept until a parameter or buffer changes."""
        return self._cached("_frozen", (*self.decoder.parameters(), *self.out.parameters(), self.pos_mean,
                                        self.pos_std, self.vel_std),
                            lambda: tuple(t.detach().contiguous() for t in self._folded()))

    def decode(self, h: torch.Tensor, last: torch.Tensor, last_vel: torch.Tensor,
               delta: torch.Tensor | None = None, steps: int | None = None) -> torch.Tensor:
        """Unroll: (B, hidden), (B, 66), (B, 66), delta (B, T, 66) or None -> states (B, T, 66)."""
        steps = steps or self.config.horizon
        if delta is not None and delta.shape[1] < steps:
            raise ValueError(f"delta has {delta.shape[1]} steps, the unroll needs {steps}")
        if not self._differentiating(h, last, last_vel, delta):
            c = self._kernels()
            if c is not None:
                return c.unroll(h, last, last_vel, delta, steps)[0]
        learning = torch.is_grad_enabled() and any(p.requires_grad for p in self.parameters())
        return _unroll(h, last, last_vel, delta, steps, *(self._folded() if learning else self._folded_frozen()))

    @torch.no_grad()
    def decode_taped(self, h: torch.Tensor, last: torch.Tensor, last_vel: torch.Tensor, delta: torch.Tensor,
                     steps: int) -> tuple[torch.Tensor, list[tuple[torch.Tensor, torch.Tensor]]]:
        """Unroll of B trajectories from one start (h (1, hidden), last/last_vel (1, 66), delta
        (B, T, 66)): states (B, steps, 66) and, per trajectory, the tape ``adjoint`` needs."""
        if delta.shape[1] < steps:
            raise ValueError(f"delta has {delta.shape[1]} steps, the unroll needs {steps}")
        b = delta.shape[0]
        c = self._kernels()
        if c is not None:
            states, tape = c.unroll(h.expand(b, -1), last.expand(b, -1), last_vel.expand(b, -1), delta, steps, True)
            return states, list(tape.unbind(0))
        states, xs, hs = _unroll_taped(h.expand(b, -1), last.expand(b, -1), last_vel.expand(b, -1), delta, steps,
                                       *self._folded_frozen())
        return states, [(xs[i], hs[i]) for i in range(b)]

    @torch.no_grad()
    def adjoint(self, tape, seeds: torch.Tensor) -> torch.Tensor:
        """d(seeds_i . x_steps)/d delta of one taped trajectory (a tape of ``decode_taped``), for
        each row of seeds (m, 66): (m, T, 66)."""
        if isinstance(tape, torch.Tensor):          # the C loops' tape
            return self._kernels().adjoint(tape, seeds, self.config.horizon)
        return _adjoint(tape[0], tape[1], seeds, self.config.horizon, *self._folded_frozen())

    def decode_jacobian(self, h: torch.Tensor, last: torch.Tensor, last_vel: torch.Tensor, delta: torch.Tensor,
                        steps: int, seeds: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One unroll (batch 1) and d(seeds_i . x_steps)/d delta for each row of seeds (m, 66):
        states (1, steps, 66) and G (m, T, 66)."""
        states, tapes = self.decode_taped(h, last, last_vel, delta, steps)
        grad = self.adjoint(tapes[0], seeds)
        if delta.shape[1] != self.config.horizon:
            grad = grad[:, :delta.shape[1]]
        return states, grad

    def forward(self, history: torch.Tensor, delta: torch.Tensor | None = None) -> torch.Tensor:
        """history (B, H, 66) -> future (B, horizon, 66)."""
        h = self.encode(history)
        return self.decode(h, history[:, -1], history[:, -1] - history[:, -2], delta)

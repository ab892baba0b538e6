"""The C loops of the goal solver (``_kernels.c``) for one VRED's weights, through ctypes.

``VRED`` uses them for every pass that needs no autograd: the encoder, the decoder unroll
(plain and taped) and the adjoint pass; training and the reference L-BFGS (which differentiate
through the network) stay on PyTorch. Where the extension was not built (no C compiler when the
package was installed) or ``AFFORDANCE_KERNELS=torch`` is set, ``VRED`` runs the TorchScript
functions of ``model.py`` instead: the same maths, three to five times slower a pass
(``benchmarks/bench_goal.py --kernels torch``).

Precision (``AFFORDANCE_KERNELS``): ``c`` (the default) stores the two GRUs' input and recurrent
weights in float16 where the CPU converts them in hardware (x86-64 with AVX2, FMA and F16C), and
computes in float32: a pass is bound by reading the weights, so it takes about three quarters
of the float32 build's time (the weight reads alone, half).
The states it gives differ from the float32 network's by about 1e-5 on average and at most
about 1e-3 (m or rad) after 30 steps, on the held-out people's histories (``test_kernels.py``
bounds it). ``c32`` keeps every weight
in float32 (within 2e-5 of the TorchScript functions); elsewhere ``c`` is ``c32``.
"""

from __future__ import annotations

import ctypes
import os

import torch

_LIB: ctypes.CDLL | None = None
_TRIED = False
_HALF = False
_INT, _PTR = ctypes.c_int, ctypes.c_void_p
#: The values ``AFFORDANCE_KERNELS`` may take.
CHOICES = ("c", "c32", "torch")


def _choice() -> str:
    value = os.environ.get("AFFORDANCE_KERNELS", "c")
    if value not in CHOICES:
        raise ValueError(f"AFFORDANCE_KERNELS={value!r}: use one of {', '.join(CHOICES)} (c: the C loops with "
                         "float16 weights where the CPU has F16C; c32: float32 weights; torch: TorchScript)")
    return value


def library() -> ctypes.CDLL | None:
    """The built kernels, or None (not built, or ``AFFORDANCE_KERNELS=torch``)."""
    global _LIB, _TRIED, _HALF
    if _choice() == "torch":
        return None
    if not _TRIED:
        _TRIED = True
        try:
            from . import _kernels
        except ImportError:
            return None
        lib = ctypes.CDLL(_kernels.__file__)        # CDLL: the interpreter lock is released per call
        lib.ap_has_half.argtypes, lib.ap_has_half.restype = [], _INT
        _HALF = bool(lib.ap_has_half())
        for suffix in ("", "_h") if _HALF else ("",):
            unroll, adjoint, sequence = (getattr(lib, f"ap_{n}{suffix}") for n in ("unroll", "adjoint", "gru_sequence"))
            unroll.argtypes = [_INT] * 5 + [_PTR] * 15
            adjoint.argtypes = [_INT] * 5 + [_PTR] * 8
            sequence.argtypes = [_INT] * 4 + [_PTR] * 7
            for fn in (unroll, adjoint, sequence):
                fn.restype = None
        _LIB = lib
    return _LIB


def available() -> bool:
    return library() is not None


def half_available() -> bool:
    """Whether the float16 build is there and this CPU runs it (x86-64 with AVX2, FMA and F16C)."""
    return library() is not None and _HALF


def half() -> bool:
    """Whether the passes store the GRU weights in float16 (``AFFORDANCE_KERNELS=c`` on a CPU
    with F16C)."""
    return half_available() and _choice() == "c"


def precision() -> str:
    """What runs the network's passes now: "c16", "c32" or "torch"."""
    return "torch" if library() is None else ("c16" if half() else "c32")


def _p(t: torch.Tensor) -> int:
    return t.data_ptr()


def _f32(t: torch.Tensor) -> torch.Tensor:
    """``t`` as the C loops read it: float32, contiguous (the tensor itself where it is already)."""
    if t.dtype == torch.float32 and t.is_contiguous():
        return t
    return t.detach().to(torch.float32).contiguous()


PANEL = 16      # _kernels.c's PANEL


def pack(w: torch.Tensor) -> torch.Tensor:
    """A (rows, n) matrix in the kernels' layout: column panels of ``PANEL``, zero-padded, each
    (rows, PANEL) and contiguous, one after the other."""
    rows, n = w.shape
    panels = -(-n // PANEL)
    padded = torch.zeros(rows, panels * PANEL)
    padded[:, :n] = w
    return padded.reshape(rows, panels, PANEL).permute(1, 0, 2).contiguous()


class Kernels:
    """One network's weights laid out for the C loops (``VRED._kernel_weights``), each matrix with
    its transpose, all packed (``pack``); with ``half`` the GRUs' input and recurrent weights in
    float16 (``half()`` says whether this CPU runs that build)."""

    def __init__(self, decoder: tuple, encoder: tuple, half: bool = False):
        lib = library()
        if lib is None:
            raise RuntimeError("the C kernels are not built (reinstall the package with a C compiler) or "
                               "AFFORDANCE_KERNELS=torch is set")
        if half and not half_available():
            raise RuntimeError("this CPU or build has no float16 passes (x86-64 with AVX2, FMA and F16C); "
                               "use AFFORDANCE_KERNELS=c32")
        self.lib, self.half = lib, half
        suffix = "_h" if half else ""
        self._unroll, self._adjoint, self._sequence = (getattr(lib, f"ap_{n}{suffix}")
                                                       for n in ("unroll", "adjoint", "gru_sequence"))
        big = (lambda t: pack(t).half()) if half else pack
        w_ih, b_ih, shift, scale, w_hh, b_hh, w_out, b_out = (_f32(t) for t in decoder)
        self.hidden, self.state = w_hh.shape[1], w_out.shape[0]
        self.w_ih, self.w_hh, self.w_out = big(w_ih), big(w_hh), pack(w_out)
        self.wt_ih, self.wt_hh, self.wt_out = big(w_ih.t()), big(w_hh.t()), pack(w_out.t())
        self.b_ih, self.b_hh, self.b_out = b_ih, b_hh, b_out
        self.in_shift, self.in_scale = shift, scale
        e_ih, e_bih, e_hh, e_bhh = (_f32(t) for t in encoder)
        self.et_ih, self.et_hh, self.e_bih, self.e_bhh = big(e_ih.t()), big(e_hh.t()), e_bih, e_bhh

    def unroll(self, h: torch.Tensor, pos: torch.Tensor, vel: torch.Tensor, delta: torch.Tensor | None,
               steps: int, taped: bool = False) -> tuple[torch.Tensor, torch.Tensor | None]:
        """h (B, H), pos/vel (B, d), delta (B, T, d) or None -> states (B, steps, d) and, when
        ``taped``, the adjoint's tape (B, steps, 5H)."""
        b, hid, d = h.shape[0], self.hidden, self.state
        h, pos, vel = _f32(h), _f32(pos), _f32(vel)
        delta = None if delta is None else _f32(delta)
        out = torch.empty(b, steps, d)
        tape = torch.empty(b, steps, 5 * hid) if taped else None
        work = torch.empty(b * (7 * hid + 5 * d))
        self._unroll(b, hid, d, steps, 0 if delta is None else delta.shape[1], _p(h), _p(pos), _p(vel),
                     None if delta is None else _p(delta), _p(self.wt_ih), _p(self.b_ih), _p(self.in_shift),
                     _p(self.in_scale), _p(self.wt_hh), _p(self.b_hh), _p(self.wt_out), _p(self.b_out), _p(out),
                     None if tape is None else _p(tape), _p(work))
        return out, tape

    def adjoint(self, tape: torch.Tensor, seeds: torch.Tensor, horizon: int) -> torch.Tensor:
        """The tape of one trajectory (steps, 5H) and seeds (m, d) -> G (m, horizon, d)."""
        m, hid, d = seeds.shape[0], self.hidden, self.state
        seeds, tape = _f32(seeds), _f32(tape)
        grad = torch.empty(m, horizon, d)
        work = torch.empty(m * (4 * d + 5 * hid))
        self._adjoint(m, hid, d, tape.shape[0], horizon, _p(tape), _p(seeds), _p(self.w_ih), _p(self.w_hh),
                      _p(self.w_out), _p(self.in_scale), _p(grad), _p(work))
        return grad

    def encode(self, features: torch.Tensor) -> torch.Tensor:
        """Encoder inputs (B, steps, 2d), already normalised -> final hidden state (B, H)."""
        b, steps, n_in = features.shape
        x = _f32(features)
        h = torch.zeros(b, self.hidden)
        work = torch.empty(b * (n_in + 6 * self.hidden))
        self._sequence(b, self.hidden, n_in, steps, _p(x), _p(self.et_ih), _p(self.e_bih),
                       _p(self.et_hh), _p(self.e_bhh), _p(h), _p(work))
        return h

"""Goal-conditioned prediction: controls delta bend the VRED rollout so the right wrist
reaches a goal p* at the end of the horizon.

    J(delta) = alpha1 * ||delta||^2 + alpha2 * ||FK_rWrist(x_T(delta)) - p*||^2

Two solvers on the same objective:

* ``solve_lbfgs``: the straightforward reference, ``torch.optim.LBFGS`` with strong-Wolfe line
  search over all of delta (T x 66), cold start.
* ``solve_fast``: Gauss-Newton. The goal term depends on delta only through the 3-D wrist
  position, so each step linearises w(delta) ~ w0 + G (delta - delta0) with G = dw/d delta
  (3 x T*66, one batched backward pass) and solves the regularised least squares in closed
  form through a 3 x 3 system:  delta = G^T (alpha1/alpha2 I + G G^T)^-1 (p* - w0 + G delta0).
  A step is kept only when it lowers the true objective (else it is halved). Warm starts
  from the previous cycle's delta.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import torch

from ..body import TorchFK
from .model import VRED

ALPHA1 = 1.0
ALPHA2 = 30.0


@dataclass
class GoalResult:
    delta: torch.Tensor        # (T, 66)
    future: torch.Tensor       # (T, 66) local states
    objective: float
    wrist: torch.Tensor        # (3,) final wrist (local frame)
    iterations: int
    evaluations: int
    seconds: float


class GoalOptimizer:
    def __init__(self, model: VRED, body, alpha1: float = ALPHA1, alpha2: float = ALPHA2):
        self.model = model.eval()
        for p in self.model.parameters():
            p.requires_grad_(False)
        self.fk = TorchFK(body, ["rWrist"], dtype=torch.float32)
        self.alpha1, self.alpha2 = alpha1, alpha2
        self.horizon = model.config.horizon

    def _start(self, history: torch.Tensor):
        """Encoder state and last position/velocity of a (H, 66) local history (no grad)."""
        with torch.no_grad():
            h = self.model.encode(history[None])
        return h, history[-1][None], (history[-1] - history[-2])[None]

    def rollout(self, start, delta: torch.Tensor) -> torch.Tensor:
        h, last, vel = start
        b = delta.shape[0]
        return self.model.decode(h.expand(b, -1), last.expand(b, -1), vel.expand(b, -1), delta)

    def wrist(self, future: torch.Tensor) -> torch.Tensor:
        return self.fk(future[:, -1])[:, 0]                   # (B, 3)

    def objective(self, delta: torch.Tensor, wrist: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return self.alpha1 * (delta ** 2).sum((-1, -2)) + self.alpha2 * ((wrist - goal) ** 2).sum(-1)

    @torch.no_grad()
    def predict(self, history: torch.Tensor) -> torch.Tensor:
        """The unconditioned network prediction (delta = 0): (T, 66)."""
        return self.model(history[None])[0]

    # ------------------------------------------------------------------ reference
    def solve_lbfgs(self, history: torch.Tensor, goal: torch.Tensor, iterations: int = 10) -> GoalResult:
        t0 = time.perf_counter()
        start = self._start(history)
        delta = torch.zeros(1, self.horizon, history.shape[-1], requires_grad=True)
        opt = torch.optim.LBFGS([delta], lr=1.0, max_iter=iterations, line_search_fn="strong_wolfe")
        evals = 0

        def closure():
            nonlocal evals
            evals += 1
            opt.zero_grad()
            loss = self.objective(delta, self.wrist(self.rollout(start, delta)), goal[None])[0]
            loss.backward()
            return loss

        opt.step(closure)
        with torch.no_grad():
            future = self.rollout(start, delta)
            wrist = self.wrist(future)
            obj = float(self.objective(delta, wrist, goal[None])[0])
        state = opt.state[opt._params[0]]
        return GoalResult(delta.detach()[0], future[0], obj, wrist[0], int(state.get("n_iter", 0)), evals,
                          time.perf_counter() - t0)

    # ------------------------------------------------------------------ fast path
    def solve_fast(self, history: torch.Tensor, goal: torch.Tensor, delta0: torch.Tensor | None = None,
                   iterations: int = 3, tol: float = 1e-6) -> GoalResult:
        t0 = time.perf_counter()
        start = self._start(history)
        d = history.shape[-1]
        delta = torch.zeros(self.horizon, d) if delta0 is None else delta0.clone()
        eye3 = torch.eye(3)
        ratio = self.alpha1 / self.alpha2
        evals = 0
        with torch.no_grad():
            future = self.rollout(start, delta[None])
            wrist = self.wrist(future)[0]
            best = float(self.objective(delta[None], wrist[None], goal[None])[0])
        evals += 1
        it = 0
        for it in range(1, iterations + 1):
            # G = d wrist / d delta: three copies of the rollout, one backward pass.
            dvar = delta[None].expand(3, -1, -1).clone().requires_grad_(True)
            w = self.wrist(self.rollout(start, dvar))                 # (3, 3)
            (grad,) = torch.autograd.grad((w * eye3).sum(), dvar)
            evals += 1
            g = grad.reshape(3, -1)                                   # (3, T*66)
            w0 = w[0].detach()
            b = goal - w0 + g @ delta.reshape(-1)
            lam = torch.linalg.solve(ratio * eye3 + g @ g.T, b)
            candidate = (g.T @ lam).reshape(self.horizon, d)
            step = candidate - delta
            accepted = False
            for _ in range(4):
                trial = delta + step
                with torch.no_grad():
                    f = self.rollout(start, trial[None])
                    wt = self.wrist(f)[0]
                    obj = float(self.objective(trial[None], wt[None], goal[None])[0])
                evals += 1
                if obj < best:
                    improvement = best - obj
                    delta, future, wrist, best, accepted = trial, f, wt, obj, True
                    break
                step = step * 0.5
            if not accepted or improvement < tol * max(best, 1e-9):
                break
        return GoalResult(delta, future[0], best, wrist, it, evals, time.perf_counter() - t0)

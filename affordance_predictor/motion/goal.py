"""Goal-conditioned prediction: controls delta bend the VRED rollout so the right wrist
reaches a goal p* at step k of the horizon (by default its end, k = T):

    J(delta) = alpha1 * sum_t w_t ||delta_t||^2 + alpha2 * ||FK_rWrist(x_k(delta)) - p*||^2

with per-step weights w_t (``controls``): "uniform" (w_t = 1, the paper's loss) or "ramp"
(w_t = (T + 1) / 2t, the default). Both have mean(1/w_t) = 1, the same total room to bend, but
the ramp makes late controls cheap: the bend grows over the horizon, and the first steps,
where the network alone is most accurate, stay close to it. On the training people (Table III
protocol, 810 events) the ramp lowered the body error at every horizon from 750 ms on (1500
ms: 0.950 -> 0.940 m; placements 1.161 -> 1.129 m), the wrist error staying level.

Online, k is the expected contact step from the time-to-contact model (``contact.py``).

Two solvers on the same objective:

* ``solve_lbfgs``: the straightforward reference, ``torch.optim.LBFGS`` with strong-Wolfe line
  search over all of delta (T x 66), cold start.
* ``solve_fast``: Gauss-Newton with Newton-chord updates. The goal term depends on delta only
  through the 3-D wrist position, so w(delta) ~ w0 + G (delta - delta0) with G = dw/d delta
  (3 x T*66: Pinocchio's wrist Jacobian at x_k seeds the decoder's hand-written adjoint pass,
  ``VRED.decode_jacobian``), and the regularised least squares has a closed form through a
  3 x 3 system: delta = W^-1 G^T (alpha1/alpha2 I + G W^-1 G^T)^-1 (p* - w(delta_k) + G delta_k).
  G is then reused for a few updates (one forward pass each), corrected after each by a
  Broyden rank-one update from the wrist motion it produced; an update is kept only when it
  lowers the true objective, and a rejected one is halved. Warm-starts from the previous
  cycle's delta.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import torch

from ..body import TorchFK
from .model import VRED

ALPHA1 = 1.0
ALPHA2 = 30.0
CONTROL_PROFILES = ("uniform", "ramp")
CONTROLS = "ramp"            # chosen on the training people, see above


@dataclass
class GoalResult:
    delta: torch.Tensor        # (T, 66)
    future: torch.Tensor       # (T, 66) local states
    objective: float
    wrist: torch.Tensor        # (3,) final wrist (local frame)
    iterations: int
    evaluations: int
    seconds: float
    cut: bool = False          # the time budget ended the updates early


class GoalOptimizer:
    def __init__(self, model: VRED, body, alpha1: float = ALPHA1, alpha2: float = ALPHA2,
                 controls: str = CONTROLS):
        if controls not in CONTROL_PROFILES:
            raise ValueError(f"controls must be one of {CONTROL_PROFILES}, not {controls!r}")
        self.model = model.eval()
        for p in self.model.parameters():
            p.requires_grad_(False)
        self.body = body
        self.fk = TorchFK(body, ["rWrist"], dtype=torch.float32)
        self.alpha1, self.alpha2 = alpha1, alpha2
        self.horizon = model.config.horizon
        self.controls = controls
        t = torch.arange(1, self.horizon + 1, dtype=torch.float32)
        # Per-step weight of ||delta_t||^2; "ramp" makes late controls cheap (the mean of 1/w is 1 in both).
        self.weights = torch.ones(self.horizon) if controls == "uniform" else (self.horizon + 1) / (2.0 * t)

    def _start(self, history: torch.Tensor):
        """Encoder state and last position/velocity of a (H, 66) local history (no grad)."""
        with torch.no_grad():
            h = self.model.encode(history[None])
        return h, history[-1][None], (history[-1] - history[-2])[None]

    def rollout(self, start, delta: torch.Tensor, steps: int | None = None) -> torch.Tensor:
        """The decoder unrolled with controls ``delta`` (B, T, 66), for ``steps`` steps (default T)."""
        h, last, vel = start
        b = delta.shape[0]
        return self.model.decode(h.expand(b, -1), last.expand(b, -1), vel.expand(b, -1), delta, steps)

    def _index(self, step: int | None) -> int:
        if step is None:
            return self.horizon - 1
        if not 1 <= step <= self.horizon:
            raise ValueError(f"goal step must be in 1..{self.horizon}, got {step}")
        return step - 1

    def wrist(self, future: torch.Tensor, step: int | None = None) -> torch.Tensor:
        return self.fk(future[:, self._index(step)])[:, 0]     # (B, 3)

    def objective(self, delta: torch.Tensor, wrist: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return (self.alpha1 * ((delta ** 2).sum(-1) * self.weights).sum(-1)
                + self.alpha2 * ((wrist - goal) ** 2).sum(-1))

    @torch.no_grad()
    def predict(self, history: torch.Tensor) -> torch.Tensor:
        """The unconditioned network prediction (delta = 0): (T, 66)."""
        return self.model(history[None])[0]

    # ------------------------------------------------------------------ reference
    def solve_lbfgs(self, history: torch.Tensor, goal: torch.Tensor, iterations: int = 10,
                    step: int | None = None) -> GoalResult:
        t0 = time.perf_counter()
        start = self._start(history)
        delta = torch.zeros(1, self.horizon, history.shape[-1], requires_grad=True)
        opt = torch.optim.LBFGS([delta], lr=1.0, max_iter=iterations, line_search_fn="strong_wolfe")
        evals = 0

        def closure():
            nonlocal evals
            evals += 1
            opt.zero_grad()
            loss = self.objective(delta, self.wrist(self.rollout(start, delta), step), goal[None])[0]
            loss.backward()
            return loss

        opt.step(closure)
        with torch.no_grad():
            future = self.rollout(start, delta)
            wrist = self.wrist(future, step)
            obj = float(self.objective(delta, wrist, goal[None])[0])
        state = opt.state[opt._params[0]]
        return GoalResult(delta.detach()[0], future[0], obj, wrist[0], int(state.get("n_iter", 0)), evals,
                          time.perf_counter() - t0)

    # ------------------------------------------------------------------ fast path
    def _wrist_and_jacobian(self, state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Pinocchio FK and translational Jacobian of the right wrist at one state (66,)."""
        q = state.detach().double().numpy()[None]
        w = self.body.positions(q, ["rWrist"])[0, 0]
        jac = self.body.jacobians(q, "rWrist")[0]
        return torch.from_numpy(w).float(), torch.from_numpy(jac).float()

    def _evaluate(self, start, delta: torch.Tensor, goal: torch.Tensor, index: int):
        with torch.no_grad():
            future = self.rollout(start, delta[None], index + 1)[0]
        w = self._wrist_and_jacobian(future[index])[0]
        return float(self.objective(delta, w, goal)), future, w

    def solve_fast(self, history: torch.Tensor, goal: torch.Tensor, delta0: torch.Tensor | None = None,
                   iterations: int = 1, chord_steps: int = 5, step: int | None = None,
                   tol_m: float = 0.002, broyden: bool = True, budget_s: float | None = None) -> GoalResult:
        """Gauss-Newton linearisations (a forward and an adjoint pass each), each followed by
        up to ``chord_steps`` Newton-chord updates that reuse its Jacobian (a forward pass each);
        an update is kept only if it lowers the objective; a further linearisation runs only
        while the wrist is more than ``tol_m`` from the goal. Returns the best controls seen.

        The goal depends only on the first k steps, so the passes unroll k steps; the full
        horizon is unrolled once at the end.

        ``budget_s`` (the node's real-time budget; None offline) stops the updates once that
        much time has passed since the call; the best controls so far are returned."""
        t0 = time.perf_counter()
        deadline = None if budget_s is None else t0 + budget_s
        cut = False
        index = self._index(step)
        start = self._start(history)
        d = history.shape[-1]
        delta = torch.zeros(self.horizon, d) if delta0 is None else delta0.clone()
        evals = 0
        eye3 = torch.eye(3)
        ratio = self.alpha1 / self.alpha2
        w_inv = (1.0 / self.weights)[:, None].expand(self.horizon, d).reshape(-1)      # (T*66,)
        best_obj, best_future, best_w = None, None, None
        accepted = False
        h, last, vel = start
        for _ in range(iterations):
            # G = dw/d delta = J_fk(x_k) dx_k/d delta. J_fk needs x_k, so the unroll runs once
            # for it, and once more with the adjoint pass seeded by J's three rows.
            future = self.rollout(start, delta[None], index + 1)[0] if best_obj is None else best_future
            w0, jac = self._wrist_and_jacobian(future[index])
            if best_obj is None:
                best_obj = float(self.objective(delta, w0, goal))
                best_future, best_w = future, w0
                evals += 1
            _, grad = self.model.decode_jacobian(h, last, vel, delta[None], index + 1, jac)
            evals += 1
            g = grad.reshape(3, -1)                                             # (3, T*66)
            # Newton-chord updates with this G: each costs one forward pass; after each, a
            # Broyden rank-one update makes G agree with the wrist motion it just observed.
            # A step that does not lower the objective is halved (the linearisation overshot);
            # every trial counts against ``chord_steps``.
            improved, w_cur, scale = False, w0, 1.0
            for _ in range(chord_steps):
                if deadline is not None and time.perf_counter() > deadline:
                    cut = True
                    break
                gw = g * w_inv
                solve = torch.linalg.inv(ratio * eye3 + gw @ g.T)
                b = goal - w_cur + g @ delta.reshape(-1)
                trial = (gw.T @ (solve @ b)).reshape(self.horizon, d)
                if scale < 1.0:
                    trial = delta + scale * (trial - delta)
                obj, fut, w = self._evaluate(start, trial, goal, index)
                evals += 1
                if obj >= best_obj:
                    scale *= 0.5
                    if scale < 0.25:
                        break
                    continue
                scale = 1.0
                if broyden:
                    s = (trial - delta).reshape(-1)
                    ss = float(s @ s)
                    if ss > 0.0:
                        g = g + torch.outer(w - w_cur - g @ s, s) / ss
                delta, best_obj, best_future, best_w, w_cur, improved = trial, obj, fut, w, w, True
            accepted = accepted or improved
            if cut or not improved or float(torch.linalg.norm(best_w - goal)) <= tol_m:
                break
        if not accepted and delta0 is not None and not cut:
            # The warm start could not be improved on: its linearisation no longer fits (the
            # goal or the motion changed). Start again from delta = 0 and keep the better.
            left = None if deadline is None else max(0.0, deadline - time.perf_counter())
            cold = self.solve_fast(history, goal, None, iterations, chord_steps, step, tol_m, broyden, left)
            if cold.objective < best_obj:
                return GoalResult(cold.delta, cold.future, cold.objective, cold.wrist, cold.iterations,
                                  evals + cold.evaluations, time.perf_counter() - t0, cold.cut)
        if best_future.shape[0] < self.horizon:
            with torch.no_grad():
                best_future = self.rollout(start, delta[None])[0]
        return GoalResult(delta, best_future, best_obj, best_w, iterations, evals, time.perf_counter() - t0, cut)

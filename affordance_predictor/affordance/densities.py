"""Log-densities and losses of the affordance models (all in torch, batched).

* Mixture of diagonal Gaussians in 2-D (the placeability MDN).
* Diagonal Gaussian in 3-D (the paper's eq. 2 for graspability).
* von Mises-Fisher on the unit sphere S^2 (p = 3) with the exact normaliser
  C3(kappa) = kappa / (4 pi sinh kappa), written stably for large and small kappa.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

LOG_2PI = math.log(2.0 * math.pi)


def mdn_log_prob(y: torch.Tensor, logits: torch.Tensor, mu: torch.Tensor, log_sigma: torch.Tensor) -> torch.Tensor:
    """log p(y) of a mixture of diagonal Gaussians.

    y (B, D), logits (B, K), mu (B, K, D), log_sigma (B, K, D) -> (B,)
    """
    z = (y[:, None, :] - mu) / torch.exp(log_sigma)                     # (B, K, D)
    comp = -0.5 * (z ** 2).sum(-1) - log_sigma.sum(-1) - 0.5 * y.shape[-1] * LOG_2PI
    return torch.logsumexp(F.log_softmax(logits, -1) + comp, dim=-1)


def mdn_mean(logits: torch.Tensor, mu: torch.Tensor) -> torch.Tensor:
    """Mixture mean: (B, D)."""
    return (torch.softmax(logits, -1)[..., None] * mu).sum(1)


def mdn_mode_kernel(logits: torch.Tensor, mu: torch.Tensor) -> torch.Tensor:
    """Mean of the most likely kernel: (B, D)."""
    k = logits.argmax(-1)
    return mu[torch.arange(len(mu)), k]


def gaussian_log_prob(y: torch.Tensor, mu: torch.Tensor, log_sigma: torch.Tensor) -> torch.Tensor:
    """Diagonal Gaussian: y, mu, log_sigma (B, D) -> (B,)."""
    z = (y - mu) / torch.exp(log_sigma)
    return -0.5 * (z ** 2).sum(-1) - log_sigma.sum(-1) - 0.5 * y.shape[-1] * LOG_2PI


def vmf_log_normaliser(kappa: torch.Tensor) -> torch.Tensor:
    """log C3(kappa) = log kappa - log(2 pi) - kappa - log(1 - exp(-2 kappa)).

    Equal to log(kappa / (4 pi sinh kappa)); finite for kappa -> 0 (limit -log(4 pi)) and for
    large kappa (no overflow of sinh).
    """
    kappa = kappa.clamp_min(1e-8)
    return torch.log(kappa) - math.log(2.0 * math.pi) - kappa - torch.log(-torch.expm1(-2.0 * kappa))


def vmf_log_prob(x: torch.Tensor, mean_dir: torch.Tensor, kappa: torch.Tensor) -> torch.Tensor:
    """log density on S^2 w.r.t. the surface measure: x, mean_dir (B, 3) unit, kappa (B,) -> (B,)."""
    return vmf_log_normaliser(kappa) + kappa * (x * mean_dir).sum(-1)


def bilinear_sample(maps: torch.Tensor, uv: torch.Tensor, size_uv: torch.Tensor) -> torch.Tensor:
    """Sample (B, H, W) maps at surface points uv (B, K, 2) of surfaces with extents size_uv (B, 2).

    Rows index v and columns u, cell centres as in ``scene.cell_centres`` -> (B, K).
    """
    grid = uv / (size_uv[:, None, :] / 2.0)                      # [-1, 1] at the surface edges
    out = F.grid_sample(maps[:, None], grid[:, :, None, :], mode="bilinear", padding_mode="border",
                        align_corners=False)
    return out[:, 0, :, 0]

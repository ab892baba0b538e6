"""Render a surface's four plane-feature maps side by side."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..scene import GRID, Scene, Surface, objects_on, plane_features  # noqa: E402


def render_plane_features(scene: Scene, surface: Surface, poses: Mapping[str, np.ndarray],
                          out: str | Path, grid: int = GRID) -> np.ndarray:
    features = plane_features(scene, surface, poses, grid=grid)
    su, sv = surface.size
    extent = (-su / 2, su / 2, -sv / 2, sv / 2)
    titles = ["occupancy", "u (m)", "v (m)", "signed distance (m)"]
    cmaps = ["gray_r", "viridis", "viridis", "RdBu"]
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.8), constrained_layout=True)
    for k, ax in enumerate(axes):
        kw = {}
        if k == 3:
            lim = float(np.abs(features[3]).max())
            kw = {"vmin": -lim, "vmax": lim}
        im = ax.imshow(features[k], origin="lower", extent=extent, cmap=cmaps[k], **kw)
        if k == 3:
            ax.contour(features[3], levels=[0.0], origin="lower", extent=extent, colors="k", linewidths=0.8)
        for fp in objects_on(scene, surface, poses):
            ax.add_patch(plt.Circle(tuple(fp.uv), fp.spec.footprint.bounding_radius, fill=False,
                                    color="tab:orange", lw=0.8))
        ax.set_title(titles[k])
        ax.set_xlabel("u (m)")
        ax.set_ylabel("v (m)")
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.suptitle(f"{scene.name}: plane features of '{surface.name}' ({grid} x {grid})")
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return features

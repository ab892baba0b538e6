"""What viewers and planners get from a prediction (``/predicted_motion/links`` and
``/predicted_motion/markers``), built from the body's links: the predictor node publishes
these, and ``affordance-predictor view-bag`` draws the same messages."""

from __future__ import annotations

import numpy as np
from visualization_msgs.msg import MarkerArray

from ..body import KEY_JOINTS, HumanBody
from ..body.description import bones, view_links
from .messages import links_cloud, prediction_markers


class PredictionViews:
    """The body's view links (``body.description.view_links``), their radii and bones."""

    def __init__(self, body: HumanBody):
        self.body = body
        links = view_links(body)
        self.names = [n for n, _ in links]
        self.radii = [r for _, r in links]
        self.bones = bones(body)
        self.key_index = [self.names.index(k) for k in KEY_JOINTS]

    def links(self, future: np.ndarray) -> np.ndarray:
        """World positions of the view links at every step of a prediction: (T, L, 3)."""
        return self.body.positions(future, self.names)

    def cloud(self, header, links: np.ndarray):
        """``/predicted_motion/links`` of ``links`` (T, L, 3)."""
        return links_cloud(header, links, self.radii)

    def markers(self, header, links: np.ndarray, q_now: np.ndarray, conditioned: bool) -> MarkerArray:
        """``/predicted_motion/markers``: key joints per step, the skeleton now (state ``q_now``)
        and predicted."""
        now = self.body.positions(q_now[None], self.names)[0]
        return prediction_markers(header, links[:, self.key_index], conditioned, now, links, self.bones)

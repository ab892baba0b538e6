"""affordance_suite: place_node, grasp_node and predictor_node in one process."""

from __future__ import annotations

import sys

from .grasp_node import GraspNode
from .place_node import PlaceNode
from .predictor_node import PredictorNode
from .run import run_nodes


def main(args=None) -> int:
    return run_nodes([PlaceNode, GraspNode, PredictorNode], args)


if __name__ == "__main__":
    sys.exit(main())

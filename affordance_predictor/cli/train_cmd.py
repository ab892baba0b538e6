"""``affordance-predictor train place|grasp|motion|vred|contact|stance|path|heads``: train the models."""

from __future__ import annotations

import argparse
from pathlib import Path

TARGETS = ("place", "grasp", "motion", "vred", "contact", "stance", "path", "heads")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("what", choices=TARGETS,
                   help="which models to train (motion: the VRED model, then the time-to-contact, the stance "
                        "and the path models; vred, contact, stance, path: only that one (path corrects the VRED "
                        "of --out, or the shipped one); heads: only the surface and object "
                        "heads, which read the eye gaze when the dataset has it)")
    p.add_argument("--data", type=Path, default=Path("data/default"), help="dataset folder (MoGaze layout)")
    p.add_argument("--out", type=Path, default=Path("models"), help="folder for the checkpoints")
    p.add_argument("--variants", nargs="+", default=None,
                   help="place: mlp conv conv_penalty transfer transfer_penalty transfer_penalty_free "
                        "mlp_penalty_free mlp_penalty_free_gaze mlp_objects mlp_objects_gaze (default all); "
                        "grasp: gaussian vmf (default both); "
                        "heads: surface surface_plain surface_rank surface_reach object (default surface object; "
                        "surface_plain: the surface head without gaze, place_surface.pt; surface_rank: instead of "
                        "surface, the head with gaze that also reads which candidate the gaze meets best; "
                        "surface_reach: instead of surface, the head with gaze that also reads how near to each "
                        "candidate the gaze comes down; the shipped place_surface_gaze.pt is the mean of surface and "
                        "surface_rank, --average); "
                        "contact: plain gate plain_gaze gate_gaze (default plain; gate: the gated model, "
                        "motion_contact_gate.pt; plain_gaze: the plain model that reads the eye gaze, "
                        "motion_contact_gaze.pt; gate_gaze: the gated model that reads it, "
                        "motion_contact_gate_gaze.pt); "
                        "path: gaze plain (default gaze: motion_path.pt, one model for streams with and without "
                        "gaze; plain: motion_path_plain.pt, trained without gaze, for streams without it)")
    p.add_argument("--epochs", type=int, default=None, help="epochs (default: per model family)")
    p.add_argument("--seed", type=int, default=None,
                   help="random seed (default: per model family; VRED's was chosen on validation loss)")
    p.add_argument("--device", default="cpu", help="cpu or cuda")
    p.add_argument("--threads", type=int, default=2, help="CPU threads for torch")
    p.add_argument("--resume", action="store_true", help="continue interrupted runs from their checkpoints")
    p.add_argument("--extra-data", type=Path, nargs="+", default=(),
                   help="heads: more dataset folders (same scene) whose people all train the gaze heads; "
                        "place, grasp, contact, stance, path, motion: dataset folders of other rooms (each with its "
                        "scene.yaml, e.g. from simulate --rooms) whose people all train the placeability / "
                        "graspability models, or the time-to-contact, stance and path models (not VRED), too")
    p.add_argument("--no-surface", action="store_true",
                   help="place: leave out the surface head without gaze (place_surface.pt), e.g. where "
                        "`train heads --variants surface_plain` trains it")
    p.add_argument("--rooms", type=Path, nargs="+", default=(),
                   help="heads: dataset folders of other rooms (each with its scene.yaml and eye gaze) whose "
                        "people all train the gaze heads too")
    p.add_argument("--average", type=Path, nargs="+", default=None, metavar="CHECKPOINT",
                   help="heads: train nothing; write the mean of these trained surface heads (place_surface "
                        "checkpoints reading the same inputs, e.g. place_surface_gaze.pt of two variants) to "
                        "--out, a file or a folder that gets the first one's file name; an average among them counts as "
                        "its members, e.g. the shipped place_surface_gaze.pt and one more head make a mean of three); "
                        "path: the same for path models (motion_path checkpoints), their corrections averaged")


def _variants(chosen, allowed, default, family: str) -> list[str]:
    """The ``--variants`` given (or ``default``), each one of ``allowed``; else a ValueError that
    names the family and the choices."""
    variants = list(chosen or default)
    unknown = set(variants) - set(allowed)
    if unknown:
        raise ValueError(f"unknown {family} variants {sorted(unknown)}; choose from {' '.join(allowed)}")
    return variants


def run(args: argparse.Namespace) -> int:
    import torch

    torch.set_num_threads(args.threads)
    seed = 0 if args.seed is None else args.seed
    if args.what == "place":
        from ..affordance.pipeline import PLACE_EPOCHS, train_place
        from ..affordance.place import VARIANTS

        variants = _variants(args.variants, list(VARIANTS), list(VARIANTS), "place")
        timings = train_place(args.data, args.out, variants, args.epochs or PLACE_EPOCHS, seed, args.device,
                              args.resume, surface_epochs=args.epochs, rooms=args.extra_data,
                              surface=not args.no_surface)
    elif args.what in ("heads", "path") and args.average:
        from ..affordance.pipeline import average_heads
        from ..motion.path import average_paths

        ignored = [flag for flag, value in (("--variants", args.variants), ("--epochs", args.epochs),
                                            ("--seed", args.seed), ("--resume", args.resume),
                                            ("--extra-data", args.extra_data), ("--rooms", args.rooms)) if value]
        if ignored:
            raise ValueError(f"--average trains nothing, so {' '.join(ignored)} would do nothing: leave "
                             f"{'it' if len(ignored) == 1 else 'them'} out, or train the members first")
        (average_heads if args.what == "heads" else average_paths)(args.average, args.out)
        return 0
    elif args.what == "heads":
        from ..affordance.pipeline import train_heads

        timings = train_heads(args.data, args.out, args.variants or ("surface", "object"), seed, args.device,
                              args.resume, epochs=args.epochs, extra=args.extra_data, rooms=args.rooms)
    elif args.what == "grasp":
        from ..affordance.pipeline import GRASP_EPOCHS, train_grasp

        heads = args.variants or ["gaussian", "vmf"]
        timings = train_grasp(args.data, args.out, heads, args.epochs or GRASP_EPOCHS, seed, args.device,
                              args.resume, rooms=args.extra_data)
    else:
        from ..motion.contact import CONTACT_EPOCHS, train_contact
        from ..motion.path import PATH_EPOCHS, train_path
        from ..motion.stance import STANCE_EPOCHS, train_stance

        timings = {}
        if args.what in ("motion", "vred"):
            from ..motion.pipeline import MOTION_EPOCHS, MOTION_SEED, train_motion

            timings = train_motion(args.data, args.out, args.epochs or MOTION_EPOCHS,
                                   MOTION_SEED if args.seed is None else args.seed, args.device, args.resume)
        own = args.what not in ("motion", "vred")   # --epochs is for the model named, not for the ones after VRED
        if args.what in ("motion", "contact"):
            kinds = (_variants(args.variants, ("plain", "gate", "plain_gaze", "gate_gaze"), ["plain"], "contact")
                     if args.what == "contact" else ["plain"])
            for kind in kinds:
                timings.update(train_contact(args.data, args.out, (own and args.epochs) or CONTACT_EPOCHS, seed,
                                             args.device, args.resume, rooms=args.extra_data,
                                             gate=kind in ("gate", "gate_gaze"), gaze=kind.endswith("_gaze")))
        if args.what in ("motion", "stance"):
            timings.update(train_stance(args.data, args.out, (own and args.epochs) or STANCE_EPOCHS, seed,
                                        args.device, args.resume, rooms=args.extra_data))
        if args.what in ("motion", "path"):
            kinds = _variants(args.variants, ("gaze", "plain"), ["gaze"], "path") if args.what == "path" else ["gaze"]
            for kind in kinds:
                timings.update(train_path(args.data, args.out, (own and args.epochs) or PATH_EPOCHS, seed,
                                          args.device, args.resume, rooms=args.extra_data, plain=kind == "plain"))
    print("training time: " + ", ".join(f"{k} {v:.0f} s" for k, v in timings.items()))
    return 0

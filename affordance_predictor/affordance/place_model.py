"""Placeability: a Mixture Density Network over the 2-D place position in a surface frame.

One model family, variants by flag (``PlaceConfig.plane``, ``penalty``, ``free_space``):
``none`` (history MLP only), ``conv`` (two conv layers over the four plane maps), ``transfer``
(the frozen encoder of a map autoencoder); a positive ``penalty`` adds the SDF penalty on
kernels in invalid regions during training; ``free_space`` moves the kernel means off the
footprints of the objects already on the surface (beyond the paper). ``SurfaceScorer`` gives the probability of each
candidate surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from ..ensemble import Ensemble
from .frames import (EYES, HEAD, gaze_dim, gaze_gate, gaze_in_head_dim, gaze_in_head_features, gaze_rank_dim,
                     gaze_rank_features, gaze_reach_dim, gaze_reach_features, history_dim,
                     history_features, newest_gaze, place_gaze_dim, place_gaze_features, surface_descriptor,
                     surface_gaze_features, to_surface_frame)

PLANE_KINDS = ("none", "conv", "transfer")


#: The placeability variant the nodes and the motion evaluation use (chosen on validation NLL,
#: see ``place.VARIANTS``), and its checkpoint file.
DEFAULT_VARIANT = "mlp_penalty_free"
DEFAULT_MODEL_FILE = f"place_{DEFAULT_VARIANT}.pt"
#: The placeability variant that also reads the eye gaze (``PlaceConfig.gaze``), and its file:
#: the nodes and the motion evaluation use it for windows with gaze where the models folder has
#: it, and ``DEFAULT_MODEL_FILE`` for those without (as the surface and object heads do).
GAZE_VARIANT = "mlp_penalty_free_gaze"
PLACE_GAZE_FILE = f"place_{GAZE_VARIANT}.pt"
#: The surface head that reads the eye gaze (used for windows with gaze; ``place_surface.pt``
#: serves those without).
SURFACE_GAZE_FILE = "place_surface_gaze.pt"


PLACE_FRAMES = ("surface", "turned")
PLACE_ANCHORS = ("carried", "on_surface")


@dataclass
class PlaceConfig:
    n_types: int = 4
    steps: int = 10
    points: int = 6            # history links + the carried object (last)
    kernels: int = 7
    hidden: int = 128
    plane: str = "conv"
    penalty: float = 0.0       # weight of the SDF penalty (0 = off)
    grid: int = 24
    dropout: float = 0.2
    free_space: bool = False   # move kernel means off the footprints of objects already there
    #: ``surface``: the surface's own frame; ``turned``: that frame turned by half a turn where the
    #: person stands on the far side of the surface's diagonal (``turn_to_person``), so that a
    #: table seen from either long side looks the same (a rectangle is its own half turn; a
    #: mirror would swap the hands). Checkpoints without the key are ``surface``.
    frame: str = "surface"
    #: Read where the eye gaze meets the surface (``frames.place_gaze_features``); windows
    #: without gaze are served too (checkpoints without the key read none).
    gaze: bool = False
    #: Share of training windows whose gaze is hidden (so one model serves both cases).
    gaze_dropout: float = 0.2
    #: Steps of gaze history it reads (``data.history.GAZE_HISTORY`` // ``STRIDE``).
    gaze_steps: int = 20
    #: Read the objects already on the surface as a set (``others_features``, pooled): where each
    #: stands, its size and how near its nearest neighbour is (a plate with a cup beside it is
    #: laid; one without is where a cup goes). Checkpoints without the key read none.
    others_set: bool = False
    #: Where the kernel means are offsets from: ``carried``, the carried object's point (u, v) in the
    #: surface frame; ``on_surface``, the point of the surface nearest to it. Checkpoints without
    #: the key are ``carried``.
    anchor: str = "carried"

    def __post_init__(self):
        if self.anchor not in PLACE_ANCHORS:
            raise ValueError(f"anchor must be one of {PLACE_ANCHORS}, not {self.anchor!r}")
        if self.plane not in PLANE_KINDS:
            raise ValueError(f"plane must be one of {PLANE_KINDS}, not {self.plane!r}")
        if self.frame not in PLACE_FRAMES:
            raise ValueError(f"frame must be one of {PLACE_FRAMES}, not {self.frame!r}")


def turn_to_person(local: torch.Tensor, surface: torch.Tensor) -> torch.Tensor:
    """(B, T, P, 3) history in the surface frame, surfaces (B, 7) -> (B,) +1 or -1: -1 where the
    newest pelvis lies on the negative side of the diagonal u / su + v / sv = 0 (people stand
    along the edges, and the diagonal meets the edges only at two corners)."""
    pelvis = local[:, -1, 0]
    side = pelvis[:, 0] * surface[:, 5] + pelvis[:, 1] * surface[:, 4]
    return torch.where(side < 0, -1.0, 1.0)


class MapEncoder(nn.Module):
    """Two conv layers with max-pooling: (B, C, 24, 24) -> (B, 32, 6, 6)."""

    def __init__(self, in_channels: int):
        super().__init__()
        self.net = nn.Sequential(
            nn.Conv2d(in_channels, 16, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2),
            nn.Conv2d(16, 32, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2))

    def forward(self, maps: torch.Tensor) -> torch.Tensor:
        return self.net(maps)


@dataclass
class AutoencoderConfig:
    n_types: int = 4
    grid: int = 24


class MapAutoencoder(nn.Module):
    """Plane maps + object-type planes -> the occupancy map after the object is placed.

    Encoder: two conv layers with max-pooling down; decoder: three conv layers up.
    """

    def __init__(self, config: AutoencoderConfig):
        super().__init__()
        self.config = config
        self.encoder = MapEncoder(4 + config.n_types)
        self.decoder = nn.Sequential(
            nn.Upsample(scale_factor=2), nn.Conv2d(32, 32, 3, padding=1), nn.ReLU(),
            nn.Upsample(scale_factor=2), nn.Conv2d(32, 16, 3, padding=1), nn.ReLU(),
            nn.Conv2d(16, 1, 3, padding=1))

    @staticmethod
    def inputs(plane: torch.Tensor, otype_onehot: torch.Tensor) -> torch.Tensor:
        """(B, 4, H, W) maps and (B, n_types) -> (B, 4 + n_types, H, W)."""
        b, _, h, w = plane.shape
        return torch.cat([plane, otype_onehot[:, :, None, None].expand(b, -1, h, w)], 1)

    def forward(self, plane: torch.Tensor, otype_onehot: torch.Tensor) -> torch.Tensor:
        """-> occupancy after placing (B, H, W); a linear output, so the MSE never saturates."""
        return self.decoder(self.encoder(self.inputs(plane, otype_onehot)))[:, 0]


def _mlp(sizes, dropout: float) -> nn.Sequential:
    layers = []
    for a, b in zip(sizes[:-2], sizes[1:-1]):
        layers += [nn.Linear(a, b), nn.ReLU(), nn.Dropout(dropout)]
    layers.append(nn.Linear(sizes[-2], sizes[-1]))
    return nn.Sequential(*layers)


N_OTHER_FEATURES = 7
OTHERS_WIDTH = 64


def others_features(others: torch.Tensor, surface: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The objects on a surface (B, M, 3: u, v, footprint radius; radius 0 pads) and the
    surfaces (B, 7) -> per object (B, M, 7): u, v, u and v over the half sizes, radius, the distance
    to the nearest other object on the surface (1 m where there is none) and that one's radius;
    and which are real (B, M)."""
    real = others[..., 2] > 0
    uv, r = others[..., :2], others[..., 2]
    half = (surface[:, None, 4:6] / 2.0).clamp_min(1e-3)
    d = torch.linalg.norm(uv[:, :, None] - uv[:, None], dim=-1)                   # (B, M, M)
    apart = real[:, :, None] & real[:, None, :] & ~torch.eye(uv.shape[1], dtype=torch.bool)[None]
    d = torch.where(apart, d, torch.full_like(d, 1.0))
    nearest, k = d.min(-1)
    nearest_r = torch.where(nearest < 1.0, r.gather(1, k), torch.zeros_like(r))
    feats = torch.cat([uv, uv / half, r[..., None], nearest[..., None], nearest_r[..., None]], -1)
    return feats * real[..., None], real


class PlaceMDN(nn.Module):
    def __init__(self, config: PlaceConfig):
        super().__init__()
        self.config = config
        h = config.hidden
        self.history = nn.Sequential(nn.Linear(history_dim(config.steps, config.points), h), nn.ReLU(),
                                     nn.Dropout(config.dropout), nn.Linear(h, h), nn.ReLU())
        plane_dim = 0
        if config.plane == "conv":
            self.maps = MapEncoder(4)
        elif config.plane == "transfer":
            self.maps = MapEncoder(4 + config.n_types)     # loaded from the autoencoder and frozen
        if config.plane != "none":
            cells = (config.grid // 4) ** 2 * 32
            self.map_proj = nn.Sequential(nn.Flatten(), nn.Linear(cells, 128), nn.ReLU())
            plane_dim = 128
        gaze_width = 0
        if config.gaze:
            gaze_width = 64
            self.gaze_net = nn.Sequential(nn.Linear(place_gaze_dim(config.gaze_steps), gaze_width), nn.ReLU())
        others_width = 0
        if config.others_set:
            others_width = OTHERS_WIDTH
            self.others_net = nn.Sequential(nn.Linear(N_OTHER_FEATURES, others_width), nn.ReLU(),
                                            nn.Linear(others_width, others_width), nn.ReLU())
        self.head = _mlp([h + config.n_types + 4 + plane_dim + gaze_width + others_width, h, config.kernels * 5],
                         config.dropout)

    def load_encoder(self, autoencoder: MapAutoencoder) -> None:
        """Take the autoencoder's encoder and freeze it (transfer learning)."""
        if self.config.plane != "transfer":
            raise ValueError("only the 'transfer' variant uses a pre-trained encoder")
        self.maps.load_state_dict(autoencoder.encoder.state_dict())
        for p in self.maps.parameters():
            p.requires_grad_(False)

    def train(self, mode: bool = True):
        super().train(mode)
        if self.config.plane == "transfer":
            self.maps.eval()          # a frozen encoder stays in eval mode
        return self

    def forward(self, hist_world: torch.Tensor, otype_onehot: torch.Tensor, surface: torch.Tensor,
                plane: torch.Tensor | None, radius: torch.Tensor | None = None, others: torch.Tensor | None = None,
                gaze: torch.Tensor | None = None, gaze_on: torch.Tensor | None = None,
                gaze_eyes: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """hist_world (B, T, P, 3), otype (B, n_types), surface (B, 7), plane (B, 4, H, W),
        radius (B,) of the carried object's footprint (keeps kernels where it fits inside the edges),
        others (B, M, 3): u, v, radius of the objects already on the surface (radius 0 = none),
        needed with ``free_space``; with ``config.gaze`` the gaze (B, G, 3), its presence (B,)
        and the eyes at the same times (B, G, 3) (None: no gaze)
        -> logits (B, K), mu (B, K, 2) in the surface frame (m), log_sigma (B, K, 2)."""
        local = to_surface_frame(hist_world, surface)
        gaze_feats = None
        if self.config.gaze:
            gaze, gaze_eyes, gaze_on = newest_gaze(gaze, gaze_eyes, gaze_on, len(hist_world), self.config.gaze_steps)
            on = gaze_gate(gaze_on, self.training, self.config.gaze_dropout)
            gaze_feats = place_gaze_features(gaze_eyes, gaze, on, surface)
        sign = None
        if self.config.frame == "turned":
            # Half a turn about the surface's centre where the person is on its far side: the
            # history, the objects there and the maps turn, and the answers turn back below.
            sign = turn_to_person(local, surface)
            xy = sign[:, None, None, None]
            local = torch.cat([local[..., :2] * xy, local[..., 2:]], -1)
            if others is not None:
                others = torch.cat([others[..., :2] * sign[:, None, None], others[..., 2:]], -1)
            if plane is not None:
                # The occupancy and distance maps turn; the cells' own coordinates (maps 1, 2)
                # are those of the turned frame already.
                turned = torch.cat([torch.flip(plane[:, :1], dims=(-2, -1)), plane[:, 1:3],
                                    torch.flip(plane[:, 3:], dims=(-2, -1))], 1)
                plane = torch.where(sign[:, None, None, None] < 0, turned, plane)
            if gaze_feats is not None:
                # Each span's share, mean u, mean v: the means turn, the shares and presence not.
                turn = torch.ones_like(gaze_feats)
                turn[:, 1:-1:3], turn[:, 2:-1:3] = sign[:, None], sign[:, None]
                gaze_feats = gaze_feats * turn
        parts = [self.history(history_features(local)), otype_onehot, surface_descriptor(surface)]
        if gaze_feats is not None:
            parts.append(self.gaze_net(gaze_feats))
        if self.config.others_set:
            if others is None:
                raise ValueError("this placeability model reads the objects on the surface: pass others (B, M, 3)")
            feats, real = others_features(others, surface)
            # Summed over the objects there (a quarter of the sum: a laid table holds a dozen).
            parts.append((self.others_net(feats) * real[..., None]).sum(1) * 0.25)
        if self.config.plane == "conv":
            parts.append(self.map_proj(self.maps(plane)))
        elif self.config.plane == "transfer":
            parts.append(self.map_proj(self.maps(MapAutoencoder.inputs(plane, otype_onehot))))
        out = self.head(torch.cat(parts, 1)).view(-1, self.config.kernels, 5)
        half = surface[:, None, 4:6] / 2.0
        if radius is not None:
            half = (half - radius[:, None, None]).clamp_min(0.0)
        logits = out[..., 0]
        # Kernel means as offsets from where the carried object is now (the last history point),
        # kept on the surface.
        carried_uv = local[:, -1, -1, None, :2]                  # (B, 1, 2)
        if self.config.anchor == "on_surface":
            # From the point of the surface nearest to the object: seconds before the placement the
            # object is metres away, and the offsets stay on the surface's own scale.
            carried_uv = torch.maximum(torch.minimum(carried_uv, half), -half)
        mu = torch.maximum(torch.minimum(carried_uv + out[..., 1:3] * 0.5, half), -half)
        if self.config.free_space:
            if others is None or radius is None:
                raise ValueError("a free_space model needs the carried object's radius and the objects on the "
                                 "surface (others)")
            mu = free_space_means(mu, others, radius, half)
        log_sigma = out[..., 3:5].clamp(-3.1, 2.0) - 1.5             # sigma in [1 cm, 1.6 m]
        if sign is not None:
            mu = mu * sign[:, None, None]           # a half turn keeps the axes of the kernels
        return logits, mu, log_sigma


FREE_SPACE_MARGIN_M = 0.005
FREE_SPACE_PASSES = 3


def free_space_means(mu: torch.Tensor, others: torch.Tensor, radius: torch.Tensor, half: torch.Tensor
                     ) -> torch.Tensor:
    """Move kernel means (B, K, 2) that overlap an object already on the surface radially out to
    its footprint's edge (plus a 5 mm margin), then back inside the edges ``half`` (B, 1, 2).

    The carried object (``radius``, (B,)) must fit beside each of ``others`` (B, M, 3). A few
    passes handle means pushed from one footprint into the next; differentiable almost everywhere,
    so the network learns with the move in place."""
    live = others[:, None, :, 2] > 0                                          # (B, 1, M)
    need = others[:, None, :, 2] + radius[:, None, None] + FREE_SPACE_MARGIN_M
    # Only the columns that hold an object somewhere in the batch (padding is mostly at the end).
    columns = torch.nonzero(live[:, 0].any(0))[:, 0].tolist()
    for _ in range(FREE_SPACE_PASSES):
        for k in columns:
            centre = others[:, None, k, :2]                                  # (B, 1, 2)
            d = mu - centre
            n = torch.linalg.norm(d, dim=-1, keepdim=True).clamp_min(1e-6)
            inside = (n[..., 0] < need[..., k]) & live[..., k]
            mu = torch.where(inside[..., None], centre + d / n * need[..., k, None], mu)
        mu = torch.maximum(torch.minimum(mu, half), -half)
    return mu


@dataclass
class SurfaceConfig:
    n_types: int = 4
    steps: int = 10
    points: int = 6
    hidden: int = 128
    dropout: float = 0.1
    #: Read the eye gaze (``frames.surface_gaze_features``); windows without gaze are served too.
    gaze: bool = False
    #: Share of training windows whose gaze is hidden (so one model serves both cases).
    gaze_dropout: float = 0.2
    #: Steps of gaze history it reads (``data.history.GAZE_HISTORY`` // ``STRIDE``).
    gaze_steps: int = 20
    #: Also read where the eyes point within the head over the history's steps
    #: (``frames.gaze_in_head_features``), with ``gaze``.
    gaze_in_head: bool = False
    #: Also read, over the newest 0.5 s, 1 s and 2 s, how often the gaze points at the candidate
    #: better than at any other (``frames.gaze_rank_features``), with ``gaze``.
    gaze_rank: bool = False
    #: Also read, at each gaze step, how near to the candidate the gaze ray comes down and how
    #: much nearer than to any other (``frames.gaze_reach_features``), with ``gaze``.
    gaze_reach: bool = False
    #: Read the room left on each candidate for the carried object (``data.history.free_share``).
    free: bool = False
    #: Read where the carried object was picked up and where the last object was put down
    #: (``context_features``); either may be unknown (-1), as at the start of a stream.
    context: bool = False
    #: Share of training windows for which each of the two is hidden (so unknown is served too).
    context_dropout: float = 0.15


#: The logit of a padded candidate: far below any real one, finite so that losses stay finite.
MASKED_LOGIT = -1e4
WRIST, CARRIED = 4, 5       # indices in the selected history points (HEAD, EYES: ``frames``)
N_CUES = 9


def surface_cues(local: torch.Tensor, surface: torch.Tensor) -> torch.Tensor:
    """Per-surface cues from the last frame of a surface-frame history (B, T, P, 3) -> (B, 9):
    the head-to-eyes vector (where the head points), the unit vector and distance from the eyes
    to the nearest point of the surface, and the heights of wrist and carried object above it."""
    last = local[:, -1]
    half = surface[:, 4:6] / 2.0
    eyes = last[:, EYES]
    nearest = torch.stack([torch.maximum(torch.minimum(eyes[:, 0], half[:, 0]), -half[:, 0]),
                           torch.maximum(torch.minimum(eyes[:, 1], half[:, 1]), -half[:, 1]),
                           torch.zeros_like(eyes[:, 0])], -1)
    to_surface = nearest - eyes
    dist = torch.linalg.norm(to_surface, dim=-1, keepdim=True).clamp_min(1e-3)
    head_dir = (eyes - last[:, HEAD]) * 10.0
    return torch.cat([head_dir, to_surface / dist, dist, last[:, WRIST, 2:3], last[:, CARRIED, 2:3]], -1)


N_CONTEXT = 6


def context_features(context: torch.Tensor | None, surfaces: torch.Tensor, b: int) -> torch.Tensor:
    """Per-candidate cues of the task so far -> (B, S, 6): for the surface the carried object
    was picked up from and for the surface of the last placement (``context`` (B, 2) surface
    indices into each window's candidates, -1 or None: not known), whether the candidate is
    that surface, whether it is known, and whether it is a table. Setting a table moves things
    from storage to the table and clearing it back, so the two say a lot about the destination
    before the walk shows it."""
    surfaces = surfaces.expand(b, *surfaces.shape[-2:])
    s = surfaces.shape[1]
    if context is None:
        context = torch.full((b, 2), -1, dtype=torch.int64)
    idx = context.clamp_min(0)
    known = (context >= 0).float()                                                   # (B, 2)
    is_table = surfaces[..., 6].gather(1, idx) * known                               # (B, 2)
    hit = (torch.arange(s)[None, :, None] == context[:, None, :]).float()            # (B, S, 2)
    return torch.stack([hit[..., 0], known[:, None, 0].expand(b, s), is_table[:, None, 0].expand(b, s),
                        hit[..., 1], known[:, None, 1].expand(b, s), is_table[:, None, 1].expand(b, s)], -1)


class SurfaceScorer(nn.Module):
    """A logit per candidate surface from the history seen in that surface's frame."""

    def __init__(self, config: SurfaceConfig):
        super().__init__()
        self.config = config
        extra = ((gaze_dim(config.gaze_steps) if config.gaze else 0)
                 + (gaze_in_head_dim(config.steps) if config.gaze and config.gaze_in_head else 0)
                 + (gaze_rank_dim(config.gaze_steps) if config.gaze and config.gaze_rank else 0)
                 + (gaze_reach_dim(config.gaze_steps) if config.gaze and config.gaze_reach else 0)
                 + (1 if config.free else 0)
                 + (N_CONTEXT if config.context else 0))
        self.net = _mlp([history_dim(config.steps, config.points) + config.n_types + 4 + N_CUES + extra,
                         config.hidden, config.hidden, 1], config.dropout)

    def forward(self, hist_world: torch.Tensor, otype_onehot: torch.Tensor, surfaces: torch.Tensor,
                gaze: torch.Tensor | None = None, gaze_on: torch.Tensor | None = None,
                gaze_eyes: torch.Tensor | None = None, mask: torch.Tensor | None = None,
                free: torch.Tensor | None = None, context: torch.Tensor | None = None,
                shared: dict | None = None) -> torch.Tensor:
        """hist_world (B, T, P, 3), otype (B, n), the candidates: one room's surfaces (S, 7) or
        each window's own (B, S, 7) with ``mask`` (B, S) true where a candidate is real (rooms
        differ in their number of surfaces; padded ones get a logit of ``MASKED_LOGIT``), and
        with ``config.gaze`` the gaze (B, G, 3), its presence (B,) and the eyes at the same times
        (B, G, 3) (None: no gaze); with ``config.free`` the share of each candidate where the
        carried object fits, (B, S) or (S,) (``data.history.free_share``); with ``config.context``
        the surface the carried object came from and that of the last placement, (B, 2) indices
        (-1 or None: not known; ``context_features``) -> logits (B, S).

        ``shared``: a dict that heads called on the same inputs pass alike, so that a feature
        one of them computed is reused by the next (``SurfaceEnsemble``); None computes all."""
        b, s = hist_world.shape[0], surfaces.shape[-2]
        memo = {} if shared is None else shared

        def part(name, make):
            if name not in memo:
                memo[name] = make()
            return memo[name]

        def base():
            hist = hist_world[:, None].expand(b, s, *hist_world.shape[1:]).reshape(b * s, *hist_world.shape[1:])
            surf = surfaces.expand(b, s, 7).reshape(b * s, 7)
            local = to_surface_frame(hist, surf)
            return [history_features(local), otype_onehot.repeat_interleave(s, 0), surface_descriptor(surf),
                    surface_cues(local, surf)]

        def gazed():
            g, eyes, g_on = newest_gaze(gaze, gaze_eyes, gaze_on, b, self.config.gaze_steps)
            # One draw of the dropped windows for every gaze cue.
            on = gaze_gate(g_on, self.training, self.config.gaze_dropout)
            return g, eyes, on, surface_gaze_features(eyes, g, on, surfaces)

        parts = list(part("base", base))
        if self.config.gaze:
            g, eyes, on, feats = part("gaze", gazed)
            parts.append(feats.reshape(b * s, -1))
            if self.config.gaze_in_head:
                parts.append(part("gaze_in_head",
                                  lambda: gaze_in_head_features(hist_world, g, on).repeat_interleave(s, 0)))
            if self.config.gaze_rank:
                steps = self.config.gaze_steps
                parts.append(part("gaze_rank", lambda: gaze_rank_features(feats[..., steps:2 * steps], on,
                                                                          mask).reshape(b * s, -1)))
            if self.config.gaze_reach:
                parts.append(part("gaze_reach", lambda: gaze_reach_features(eyes, g, on, surfaces,
                                                                            mask).reshape(b * s, -1)))
        if self.config.free:
            if free is None:
                raise ValueError("this surface head reads the room left on each candidate: pass free (B, S)")
            parts.append(free.expand(b, s).reshape(b * s, 1))
        if self.config.context:
            def task():
                c = context
                if c is not None and self.training and self.config.context_dropout > 0:
                    hide = torch.rand(c.shape) < self.config.context_dropout
                    c = c.masked_fill(hide, -1)
                return context_features(c, surfaces, b).reshape(b * s, N_CONTEXT)
            parts.append(part("context", task))
        logits = self.net(torch.cat(parts, 1)).view(b, s)
        return logits if mask is None else logits.masked_fill(~mask, MASKED_LOGIT)


class SurfaceEnsemble(Ensemble):
    """Surface heads that read the same inputs, with their probabilities averaged: the logits
    are the log of the members' mean softmax (a softmax of them is that mean; padded candidates
    keep ``MASKED_LOGIT``). Called as a ``SurfaceScorer``; its ``config`` is the first member's,
    which says what it reads (gaze, room left, task context)."""

    MEMBER = SurfaceScorer
    #: What every member must read alike, since they are called on the same inputs.
    SHARED = ("n_types", "steps", "points", "gaze", "gaze_steps", "free", "context")
    WHAT = "surface heads"

    def forward(self, hist_world: torch.Tensor, otype_onehot: torch.Tensor, surfaces: torch.Tensor,
                gaze: torch.Tensor | None = None, gaze_on: torch.Tensor | None = None,
                gaze_eyes: torch.Tensor | None = None, mask: torch.Tensor | None = None,
                free: torch.Tensor | None = None, context: torch.Tensor | None = None) -> torch.Tensor:
        # The features the members read alike are computed once (in training each member keeps
        # its own draws of the hidden gaze and context).
        shared = None if self.training else {}
        probs = torch.stack([torch.softmax(m(hist_world, otype_onehot, surfaces, gaze, gaze_on, gaze_eyes, mask=mask,
                                             free=free, context=context, shared=shared), -1)
                             for m in self.members]).mean(0)
        logits = torch.log(probs.clamp_min(1e-30))
        return logits if mask is None else logits.masked_fill(~mask, MASKED_LOGIT)

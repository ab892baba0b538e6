"""Moving world-frame histories into surface and object frames (torch, batched)."""

from __future__ import annotations

import torch


def to_surface_frame(points: torch.Tensor, surface: torch.Tensor) -> torch.Tensor:
    """World points (B, ..., 3) -> surface frame, for surfaces (B, 7) = cx, cy, yaw, h, su, sv, is_table."""
    shape = points.shape
    p = points.reshape(shape[0], -1, 3)
    c, s = torch.cos(surface[:, 2])[:, None], torch.sin(surface[:, 2])[:, None]
    dx, dy = p[..., 0] - surface[:, 0:1], p[..., 1] - surface[:, 1:2]
    out = torch.stack([c * dx + s * dy, -s * dx + c * dy, p[..., 2] - surface[:, 3:4]], -1)
    return out.reshape(shape)


def approach_yaw(rel: torch.Tensor) -> torch.Tensor:
    """(B, T, P, 3) history seen from the object -> (B,): the yaw of the horizontal direction
    from the object to the newest pelvis (the first point)."""
    pelvis = rel[:, -1, 0]
    return torch.atan2(pelvis[:, 1], pelvis[:, 0])


def turn_z(v: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """Vectors (B, ..., 3) turned by ``yaw`` (B,) about the vertical axis."""
    c = torch.cos(yaw).view(-1, *([1] * (v.dim() - 1)))
    s = torch.sin(yaw).view(-1, *([1] * (v.dim() - 1)))
    x, y = v[..., 0:1], v[..., 1:2]
    return torch.cat([c * x - s * y, s * x + c * y, v[..., 2:]], -1)


def surface_descriptor(surface: torch.Tensor) -> torch.Tensor:
    """(B, 7) -> (B, 4): is_table, height, size u, size v."""
    return torch.stack([surface[:, 6], surface[:, 3], surface[:, 4], surface[:, 5]], -1)


def history_features(hist: torch.Tensor) -> torch.Tensor:
    """(B, T, P, 3) in a local frame -> (B, 2 * T * P * 3 / T ...) flat features:
    the last pose, and the motion relative to it (scaled so 1 s of walking is ~1)."""
    last = hist[:, -1:]                                          # (B, 1, P, 3)
    motion = (hist - last) * 2.0
    return torch.cat([motion.flatten(1), last.flatten(1)], 1)


def history_dim(steps: int, points: int) -> int:
    return steps * points * 3 + points * 3


# ---------------------------------------------------------------------- eye gaze
#: A gaze ray counts as landing on a surface this far outside its edges (m).
GAZE_HIT_MARGIN_M = 0.01


def gaze_dim(steps: int) -> int:
    """Gaze features per candidate: two per step, and the presence flag."""
    return 2 * steps + 1


def newest_gaze(gaze: torch.Tensor | None, eyes: torch.Tensor | None, gaze_on: torch.Tensor | None, batch: int,
                steps: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The newest ``steps`` of a gaze window (B, G, 3), of the eyes at the same times, and the
    presence (B,); without gaze (``gaze`` None) zeros, which the features read as absent."""
    if gaze is None:
        zeros = torch.zeros(batch, steps, 3)
        return zeros, zeros, torch.zeros(batch)
    return gaze[:, -steps:], eyes[:, -steps:], gaze_on


def gaze_gate(gaze_on: torch.Tensor, training: bool, dropout: float) -> torch.Tensor:
    """Presence (B,), with whole gaze windows dropped at random while training, so that one set
    of weights serves streams with and without gaze."""
    if training and dropout > 0:
        gaze_on = gaze_on * (torch.rand_like(gaze_on) >= dropout).float()
    return gaze_on


def _gaze_in_surface_frames(eyes: torch.Tensor, gaze: torch.Tensor, surfaces: torch.Tensor):
    """Eyes (B, T, 3) and unit gaze (B, T, 3) in the world, in the frame of each candidate: one
    room's surfaces (S, 7) or each window's own (B, S, 7) -> the eyes' u, v and height above
    the surface, the gaze's u, v, z (each (B, T, S)), and the half sizes u, v ((S,) or (B, 1, S))."""
    b, t = eyes.shape[:2]
    s = surfaces.shape[-2]
    # Columns as (S,) or (B, 1, S), so that they broadcast over (B, T, S).
    col = (lambda k: surfaces[:, k]) if surfaces.dim() == 2 else (lambda k: surfaces[:, None, :, k])
    c, sn = torch.cos(col(2)), torch.sin(col(2))
    dx = eyes[:, :, None, 0] - col(0)
    dy = eyes[:, :, None, 1] - col(1)
    eu, ev, ez = c * dx + sn * dy, -sn * dx + c * dy, eyes[:, :, None, 2] - col(3)
    gu = c * gaze[:, :, None, 0] + sn * gaze[:, :, None, 1]
    gv = -sn * gaze[:, :, None, 0] + c * gaze[:, :, None, 1]
    gz = gaze[:, :, None, 2].expand(b, t, s)
    return eu, ev, ez, gu, gv, gz, col(4) / 2, col(5) / 2


def surface_gaze_features(eyes: torch.Tensor, gaze: torch.Tensor, gaze_on: torch.Tensor, surfaces: torch.Tensor,
                          training: bool = False, dropout: float = 0.0) -> torch.Tensor:
    """Where the gaze lands, per candidate surface: eyes (B, T, 3) and unit gaze (B, T, 3) in the
    world, presence (B,), surfaces (S, 7) or per window (B, S, 7) -> (B, S, 2T + 1): at each step, whether the surface
    is the first one the gaze ray meets (within its edges plus ``GAZE_HIT_MARGIN_M``), and the
    cosine between the gaze and the direction to the surface's nearest point; then the
    presence flag. Zero without gaze."""
    b = eyes.shape[0]
    s = surfaces.shape[-2]
    eu, ev, ez, gu, gv, gz, half_u, half_v = _gaze_in_surface_frames(eyes, gaze, surfaces)     # (B, T, S)
    down = gz < -1e-3
    dist = torch.where(down, -ez / torch.where(down, gz, -torch.ones_like(gz)), torch.full_like(ez, float("inf")))
    hu, hv = eu + dist.clamp(max=50.0) * gu, ev + dist.clamp(max=50.0) * gv
    inside = (hu.abs() <= half_u + GAZE_HIT_MARGIN_M) & (hv.abs() <= half_v + GAZE_HIT_MARGIN_M) & (dist > 0) & down
    dist = torch.where(inside, dist, torch.full_like(dist, float("inf")))
    first = (dist == dist.min(-1, keepdim=True).values) & torch.isfinite(dist)             # (B, T, S)
    nu = torch.maximum(torch.minimum(eu, half_u), -half_u)
    nv = torch.maximum(torch.minimum(ev, half_v), -half_v)
    to = torch.stack([nu - eu, nv - ev, -ez], -1)
    cos = (to * torch.stack([gu, gv, gz], -1)).sum(-1) / torch.linalg.norm(to, dim=-1).clamp_min(1e-3)
    on = gaze_gate(gaze_on, training, dropout)[:, None, None]
    feats = torch.cat([first.float().permute(0, 2, 1), cos.permute(0, 2, 1)], -1) * on       # (B, S, 2T)
    return torch.cat([feats, on.expand(b, s, 1)], -1)


#: A candidate counts as the one the gaze points at best while its cosine is within this of the
#: best candidate's (levels of one shelf, seen from afar, share the direction).
GAZE_RANK_TOL = 0.02


def gaze_rank_features(cos: torch.Tensor, gaze_on: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
    """Which candidate the gaze points at best, over time: the cosines of ``surface_gaze_features``
    (B, S, T), presence (B,), real candidates (B, S) (None: all) -> (B, S, n), for each span of
    newest steps in ``PLACE_GAZE_SPANS`` (within T) the share of its steps at which the candidate's
    cosine is within ``GAZE_RANK_TOL`` of the best real candidate's. A head that scores each
    candidate alone sees how well the gaze meets it, not whether another is met better (the eyes
    on a shelf behind the table meet the table's far edge well, too). Zero without gaze."""
    if mask is not None:
        cos = cos.masked_fill(~mask[..., None], -2.0)
    best = cos >= cos.max(1, keepdim=True).values - GAZE_RANK_TOL                     # (B, S, T)
    if mask is not None:
        best = best & mask[..., None]
    shares = [best[..., -k:].float().mean(-1) for k in place_gaze_spans(cos.shape[-1])]
    return torch.stack(shares, -1) * gaze_on[:, None, None]


def gaze_rank_dim(steps: int) -> int:
    return len(place_gaze_spans(steps))


#: Beyond this distance from a candidate's edges, a gaze ray meeting its plane is read as missing it (m).
GAZE_REACH_CAP_M = 2.0


def gaze_reach_features(eyes: torch.Tensor, gaze: torch.Tensor, gaze_on: torch.Tensor, surfaces: torch.Tensor,
                        mask: torch.Tensor | None = None) -> torch.Tensor:
    """How near to each candidate the gaze lands: eyes (B, T, 3) and unit gaze (B, T, 3) in the
    world, presence (B,), surfaces (S, 7) or per window (B, S, 7), real candidates (B, S) (None:
    all) -> (B, S, 2T): at each step the closeness 1 - d / ``GAZE_REACH_CAP_M`` (0 beyond it),
    where d is the distance from the point where the ray meets the candidate's plane from above
    to the candidate's rectangle (0 inside it; a ray that does not meet the plane from above has
    closeness 0), and that closeness less the best of the other real candidates'. The cosine to
    a candidate's nearest point (``surface_gaze_features``) is high for a big table whose far
    edge the eyes pass on their way to a shelf behind it; where the ray comes down tells them
    apart, and the difference to the others says which one it is nearest. Zero without gaze."""
    s = surfaces.shape[-2]
    eu, ev, ez, gu, gv, gz, half_u, half_v = _gaze_in_surface_frames(eyes, gaze, surfaces)     # (B, T, S)
    down = (gz < -1e-3) & (ez > 0)
    dist = torch.where(down, -ez / torch.where(down, gz, -torch.ones_like(gz)), torch.zeros_like(gz)).clamp(max=50.0)
    hu, hv = eu + dist * gu, ev + dist * gv
    off = torch.sqrt((hu.abs() - half_u).clamp_min(0.0) ** 2 + (hv.abs() - half_v).clamp_min(0.0) ** 2)
    near = torch.where(down, 1.0 - off.clamp(max=GAZE_REACH_CAP_M) / GAZE_REACH_CAP_M, torch.zeros_like(off))
    near = near.permute(0, 2, 1)                                                       # (B, S, T)
    if mask is not None:
        near = near.masked_fill(~mask[..., None], 0.0)
    if s > 1:
        ranked = near if mask is None else near.masked_fill(~mask[..., None], -1.0)
        top, idx = ranked.topk(2, dim=1)                                               # (B, 2, T)
        first = torch.arange(s)[None, :, None] == idx[:, :1]                           # (B, S, T)
        others = torch.where(first, top[:, 1:2], top[:, :1]).clamp_min(0.0)
    else:
        others = torch.zeros_like(near)
    rel = near - others
    if mask is not None:
        rel = rel.masked_fill(~mask[..., None], 0.0)
    return torch.cat([near, rel], -1) * gaze_on[:, None, None]


def gaze_reach_dim(steps: int) -> int:
    return 2 * steps


#: How far outside a surface's edges a gaze hit is still read as a place (m).
PLACE_GAZE_REACH_M = 0.3
#: The spans of newest gaze steps the placeability MDN summarises (``place_gaze_features``):
#: the last 0.5 s, 1 s and 2 s at the models' 10 steps a second.
PLACE_GAZE_SPANS = (5, 10, 20)


def place_gaze_dim(steps: int) -> int:
    """Gaze features of the placeability MDN (``place_gaze_features``): three per span of
    ``PLACE_GAZE_SPANS`` (within ``steps``), and the presence flag."""
    return 3 * len(place_gaze_spans(steps)) + 1


def place_gaze_spans(steps: int) -> tuple[int, ...]:
    return tuple(sorted({min(k, steps) for k in PLACE_GAZE_SPANS}))


def place_gaze_features(eyes: torch.Tensor, gaze: torch.Tensor, gaze_on: torch.Tensor, surface: torch.Tensor
                        ) -> torch.Tensor:
    """Where the gaze lands on one surface, in that surface's frame: eyes (B, T, 3) and unit gaze
    (B, T, 3) in the world, presence (B,), surfaces (B, 7) -> (B, 3 n + 1): for each span of
    newest steps in ``PLACE_GAZE_SPANS`` the share of its steps whose ray meets the surface's
    plane from above within ``PLACE_GAZE_REACH_M`` of its edges, and the mean u and v (m) of
    those hits (0 without any); then the presence flag. Zero without gaze. The eyes land where
    the hand is going before it (``HUMAN_MOTION_FACTS.md``, eye-hand) and, while walking,
    alternate between the path and the goal: means over spans follow the goal without jumping
    at each saccade, as the newest hit alone would."""
    # Each window's one surface as a single candidate: (B, T, 1) -> (B, T).
    eu, ev, ez, gu, gv, gz, half_u, half_v = (x[..., 0] for x in _gaze_in_surface_frames(eyes, gaze, surface[:, None]))
    down = (gz < -1e-3) & (ez > 0)
    dist = torch.where(down, -ez / torch.where(down, gz, -torch.ones_like(gz)), torch.zeros_like(gz)).clamp(max=20.0)
    hu, hv = eu + dist * gu, ev + dist * gv
    hit = (down & (hu.abs() <= half_u + PLACE_GAZE_REACH_M) & (hv.abs() <= half_v + PLACE_GAZE_REACH_M)).float()
    on = gaze_on[:, None]
    feats = []
    for k in place_gaze_spans(gaze.shape[1]):
        h = hit[:, -k:]
        n = h.sum(1, keepdim=True)
        mean_u = (hu[:, -k:] * h).sum(1, keepdim=True) / n.clamp_min(1.0)
        mean_v = (hv[:, -k:] * h).sum(1, keepdim=True) / n.clamp_min(1.0)
        feats += [n / k, mean_u, mean_v]
    return torch.cat([torch.cat(feats, -1) * on, on], -1)


#: Indices of the head and the eyes in the selected history points (``data.history.POINTS``).
HEAD, EYES = 1, 2


def gaze_in_head_dim(steps: int) -> int:
    """Eye-in-head cues per window (``gaze_in_head_features``): three per history step."""
    return 3 * steps


def gaze_in_head_features(hist_world: torch.Tensor, gaze: torch.Tensor, on: torch.Tensor) -> torch.Tensor:
    """Where the eyes point within the head, at each history step: the selected history
    (B, T, P, 3, world; head and eyes at ``HEAD``, ``EYES``), the gaze (B, G >= T, 3, unit,
    world; its newest T steps are the history's times) and its presence (B,) -> (B, 3T): the
    cosine and sine of the gaze's yaw from the head's (the horizontal head-to-eyes direction)
    and the cosine between the gaze and the head-to-eyes vector. The eyes turn at most about 30
    degrees within the head (Smeets, Hayhoe & Ballard 1996): a target beyond that, as behind a
    person turning round, is looked towards at the edge of the range, so a surface the ray
    crosses there need not be the one looked for. Zero without gaze."""
    gaze = gaze[:, -hist_world.shape[1]:]
    forward = hist_world[:, :, EYES] - hist_world[:, :, HEAD]
    fh = forward[..., :2] / torch.linalg.norm(forward[..., :2], dim=-1, keepdim=True).clamp_min(1e-6)
    gh = gaze[..., :2] / torch.linalg.norm(gaze[..., :2], dim=-1, keepdim=True).clamp_min(1e-6)
    cos_yaw = (fh * gh).sum(-1)
    sin_yaw = fh[..., 0] * gh[..., 1] - fh[..., 1] * gh[..., 0]
    cos_3d = (forward * gaze).sum(-1) / torch.linalg.norm(forward, dim=-1).clamp_min(1e-6)
    return torch.cat([cos_yaw, sin_yaw, cos_3d], -1) * on[:, None]


def object_gaze_features(eyes: torch.Tensor, gaze: torch.Tensor, gaze_on: torch.Tensor, objects: torch.Tensor,
                         training: bool = False, dropout: float = 0.0) -> torch.Tensor:
    """Where the gaze points, per candidate object: eyes and gaze (B, T, 3), presence (B,),
    objects (B, O, 3) -> (B, O, 2T + 1): at each step, the cosine between the gaze and the
    direction to the object, and whether it is the object the gaze points closest to; then the
    presence flag. Zero without gaze."""
    b, o = objects.shape[:2]
    to = objects[:, None] - eyes[:, :, None]                                            # (B, T, O, 3)
    cos = (to * gaze[:, :, None]).sum(-1) / torch.linalg.norm(to, dim=-1).clamp_min(1e-3)
    closest = (cos == cos.max(-1, keepdim=True).values).float()
    on = gaze_gate(gaze_on, training, dropout)[:, None, None]
    feats = torch.cat([cos.permute(0, 2, 1), closest.permute(0, 2, 1)], -1) * on
    return torch.cat([feats, on.expand(b, o, 1)], -1)

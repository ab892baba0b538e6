"""Affordance densities, models and training: numerical checks against independent code."""

from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np
import pytest
import torch
from scipy import integrate, stats

from affordance_predictor.affordance import place_model
from affordance_predictor.affordance.densities import (
    bilinear_sample, gaussian_log_prob, mdn_log_prob, vmf_log_normaliser, vmf_log_prob,
)
from affordance_predictor.affordance.frames import turn_z
from affordance_predictor.affordance.grasp_model import GraspConfig, GraspNet, ObjectConfig, ObjectScorer
from affordance_predictor.affordance.place import sdf_penalty, valid
from affordance_predictor.affordance.place_model import (
    AutoencoderConfig, MapAutoencoder, PlaceConfig, PlaceMDN, SurfaceConfig, SurfaceScorer,
    FREE_SPACE_MARGIN_M, free_space_means,
)
from affordance_predictor.training import CheckpointError, TrainConfig, fit, load_checkpoint, save_checkpoint

torch.manual_seed(0)


def random_mixture(k=7, d=2):
    return torch.randn(1, k), torch.randn(1, k, d) * 0.3, torch.rand(1, k, d) * -1.5 - 1.0


def test_mdn_density_integrates_to_one():
    logits, mu, log_sigma = random_mixture()
    xs = np.linspace(-3, 3, 601)
    uu, vv = np.meshgrid(xs, xs)
    pts = torch.tensor(np.stack([uu.ravel(), vv.ravel()], -1), dtype=torch.float64)
    p = torch.exp(mdn_log_prob(pts, logits.double().expand(len(pts), -1), mu.double().expand(len(pts), -1, -1),
                               log_sigma.double().expand(len(pts), -1, -1)))
    total = float(p.sum()) * (xs[1] - xs[0]) ** 2
    assert abs(total - 1.0) < 1e-3, total


def test_mdn_nll_matches_scipy():
    logits, mu, log_sigma = random_mixture()
    y = torch.randn(5, 2) * 0.3
    ours = mdn_log_prob(y, logits.expand(5, -1), mu.expand(5, -1, -1), log_sigma.expand(5, -1, -1)).double()
    w = torch.softmax(logits, -1)[0].double().numpy()
    ref = []
    for point in y.double().numpy():
        dens = sum(w[k] * stats.multivariate_normal(mu[0, k].double().numpy(),
                                                    np.diag(np.exp(2 * log_sigma[0, k].double().numpy()))).pdf(point)
                   for k in range(7))
        ref.append(math.log(dens))
    np.testing.assert_allclose(ours.numpy(), ref, rtol=1e-4, atol=1e-4)


def test_gaussian_nll_matches_scipy_and_integrates():
    mu, log_sigma = torch.randn(4, 3) * 0.1, torch.rand(4, 3) * -1 - 1.5
    y = mu + torch.randn(4, 3) * 0.1
    ours = gaussian_log_prob(y.double(), mu.double(), log_sigma.double()).numpy()
    ref = [stats.multivariate_normal(mu[i].double().numpy(), np.diag(np.exp(2 * log_sigma[i].double().numpy())))
           .logpdf(y[i].double().numpy()) for i in range(4)]
    np.testing.assert_allclose(ours, ref, rtol=1e-6, atol=1e-6)
    # Integral over a box of +-6 sigma, on a grid.
    s = torch.exp(log_sigma[0]).double()
    axes = [np.linspace(float(mu[0, i] - 6 * s[i]), float(mu[0, i] + 6 * s[i]), 81) for i in range(3)]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    dens = torch.exp(gaussian_log_prob(torch.from_numpy(g), mu[:1].double().expand(len(g), 3),
                                       log_sigma[:1].double().expand(len(g), 3))).numpy()
    cell = np.prod([a[1] - a[0] for a in axes])
    assert abs(dens.sum() * cell - 1.0) < 5e-3


@pytest.mark.parametrize("kappa", [1e-4, 0.5, 3.0, 40.0, 700.0])
def test_vmf_normaliser_against_numerical_integration(kappa):
    # Integral of exp(kappa cos(theta)) over S^2 = 2 pi * int_0^pi exp(kappa cos t) sin t dt = 1 / C3.
    log_c = float(vmf_log_normaliser(torch.tensor(kappa, dtype=torch.float64)))
    if kappa < 300:
        val, _ = integrate.quad(lambda t: math.exp(kappa * math.cos(t)) * math.sin(t), 0, math.pi, epsabs=0,
                                epsrel=1e-10, limit=200)
        assert abs(log_c + math.log(2 * math.pi * val)) < 1e-6
    else:
        # Same integral with the peak factored out: exp(kappa) * int exp(kappa (cos t - 1)) sin t dt.
        val, _ = integrate.quad(lambda t: math.exp(kappa * (math.cos(t) - 1)) * math.sin(t), 0, math.pi,
                                points=[1e-3, 0.05], limit=200)
        assert abs(log_c + kappa + math.log(2 * math.pi * val)) < 1e-6
    assert math.isfinite(log_c)


def test_vmf_density_integrates_over_the_sphere():
    mean = torch.nn.functional.normalize(torch.tensor([[0.3, -0.5, 0.8]], dtype=torch.float64), dim=-1)
    n = 400
    theta = (np.arange(n) + 0.5) / n * np.pi
    phi = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * np.pi
    tt, pp = np.meshgrid(theta, phi, indexing="ij")
    x = torch.from_numpy(np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], -1).reshape(-1, 3))
    for kappa in (0.1, 5.0, 50.0):
        dens = torch.exp(vmf_log_prob(x, mean.expand(len(x), 3), torch.full((len(x),), kappa, dtype=torch.float64)))
        total = float((dens.numpy() * np.sin(tt).ravel()).sum()) * (np.pi / n) * (2 * np.pi / (2 * n))
        assert abs(total - 1.0) < 2e-3, (kappa, total)


def test_bilinear_sample_reads_cell_centres():
    maps = torch.arange(24 * 24, dtype=torch.float32).view(1, 24, 24)
    size = torch.tensor([[1.2, 0.6]])
    # Centre of cell (row 5, col 7).
    uv = torch.tensor([[[(7 + 0.5) / 24 * 1.2 - 0.6, (5 + 0.5) / 24 * 0.6 - 0.3]]])
    assert float(bilinear_sample(maps, uv, size)[0, 0]) == pytest.approx(5 * 24 + 7)


def _place_batch(b=8, n_types=4):
    surface = torch.tensor([[2.0, 2.2, 0.0, 0.74, 1.4, 0.85, 1.0]]).expand(b, 7)
    plane = torch.zeros(b, 4, 24, 24)
    plane[:, 3] = 0.2
    return {"hist": torch.randn(b, 10, 6, 3) * 0.3 + torch.tensor([2.0, 2.0, 1.0]),
            "otype": torch.nn.functional.one_hot(torch.randint(0, n_types, (b,)), n_types).float(),
            "surface": surface, "surface_idx": torch.zeros(b, dtype=torch.long), "plane": plane,
            "target": torch.rand(b, 2) * 0.6 - 0.3, "radius": torch.full((b,), 0.04),
            "others": torch.zeros(b, 12, 3)}


@pytest.mark.parametrize("plane", ["none", "conv", "transfer"])
def test_place_model_shapes_and_kernels_on_the_surface(plane):
    model = PlaceMDN(PlaceConfig(plane=plane))
    batch = _place_batch()
    logits, mu, log_sigma = model(batch["hist"], batch["otype"], batch["surface"], batch["plane"])
    assert logits.shape == (8, 7) and mu.shape == (8, 7, 2) and log_sigma.shape == (8, 7, 2)
    assert (mu.abs() <= batch["surface"][:, None, 4:6] / 2 + 1e-6).all()


@pytest.mark.parametrize("plane", ["none", "conv"])
def test_a_turned_place_model_answers_a_half_turned_room_turned(plane):
    # The room turned by half a turn about the surface's centre (the history, the objects on it
    # and its maps): the turned frame gives the same mixture turned; the surface frame does not.
    torch.manual_seed(5)
    batch = _place_batch(6)
    batch["others"] = torch.cat([torch.rand(6, 12, 2) * 0.8 - 0.4, torch.rand(6, 12, 1) * 0.06], -1)
    batch["plane"] = torch.rand(6, 4, 24, 24)
    g = (torch.arange(24) + 0.5) / 24 - 0.5
    batch["plane"][:, 1], batch["plane"][:, 2] = g[None, :] * 1.4, g[:, None] * 0.85    # cell u, v
    centre = batch["surface"][:, None, None, :2]
    hist = batch["hist"].clone()
    hist[..., :2] = 2 * centre - hist[..., :2]
    others = batch["others"].clone()
    others[..., :2] *= -1
    maps = batch["plane"].clone()
    maps[:, 0], maps[:, 3] = torch.flip(maps[:, 0], (-2, -1)), torch.flip(maps[:, 3], (-2, -1))
    for frame, equal in (("turned", True), ("surface", False)):
        model = PlaceMDN(PlaceConfig(plane=plane, free_space=True, frame=frame)).eval()
        a = model(batch["hist"], batch["otype"], batch["surface"], batch["plane"], batch["radius"], batch["others"])
        b = model(hist, batch["otype"], batch["surface"], maps, batch["radius"], others)
        same = (torch.allclose(a[0], b[0], atol=1e-5) and torch.allclose(a[1], -b[1], atol=1e-5)
                and torch.allclose(a[2], b[2], atol=1e-5))
        assert same == equal, frame
    with pytest.raises(ValueError, match="frame must be one of"):
        PlaceConfig(frame="world")


def test_place_gaze_features_put_the_hits_in_the_surface_frame():
    """Gaze rays from above onto a turned surface land where they point, in that surface's frame:
    each span of newest steps gives the share of its steps that hit and their mean u, v. A ray
    going up, one landing far off the surface, and a window without gaze read as no hit."""
    from affordance_predictor.affordance.frames import PLACE_GAZE_REACH_M, PLACE_GAZE_SPANS, place_gaze_features

    assert PLACE_GAZE_SPANS == (5, 10, 20)
    yaw = 0.6
    surface = torch.tensor([[1.0, -0.5, yaw, 0.75, 1.4, 0.8, 1.0]])
    c, s = math.cos(yaw), math.sin(yaw)

    def world(u, v, z=0.75):
        return torch.tensor([1.0 + c * u - s * v, -0.5 + s * u + c * v, z])

    eyes = torch.tensor([0.2, -1.2, 1.6])
    ray = lambda p: torch.nn.functional.normalize(p - eyes, dim=0)                 # noqa: E731
    up = torch.tensor([0.0, 0.6, 0.8])
    assert 2.0 > 0.7 + PLACE_GAZE_REACH_M                    # u = 2 lies beyond the reach
    # 20 steps, oldest first: 10 up, 5 far off the surface, 3 at (0.3, -0.2), 2 at (-0.5, 0.1).
    gaze = torch.stack([up] * 10 + [ray(world(2.0, 0.0))] * 5 + [ray(world(0.3, -0.2))] * 3
                       + [ray(world(-0.5, 0.1))] * 2)[None]
    f = place_gaze_features(eyes.expand(1, 20, 3), gaze, torch.ones(1), surface)[0]
    assert f.shape == (10,)
    share_u_v = f[:9].view(3, 3)
    for (share, u, v), k in zip(share_u_v.tolist(), PLACE_GAZE_SPANS):
        assert share == pytest.approx(5 / k)
        assert u == pytest.approx((3 * 0.3 + 2 * -0.5) / 5, abs=1e-5)
        assert v == pytest.approx((3 * -0.2 + 2 * 0.1) / 5, abs=1e-5)
    assert float(f[9]) == 1.0
    # The other way round the newest 10 steps look up: no hit there, a quarter of all 20.
    f = place_gaze_features(eyes.expand(1, 20, 3), gaze.flip(1), torch.ones(1), surface)[0]
    assert f[:6].tolist() == [0.0] * 6 and float(f[6]) == pytest.approx(0.25)
    assert (place_gaze_features(eyes.expand(1, 20, 3), gaze, torch.zeros(1), surface) == 0).all()


def test_a_place_model_reading_the_gaze_serves_windows_without_it():
    """With ``gaze`` the MDN answers to where the eyes land on the surface; a window without
    gaze (None, or presence 0) gets the same answer either way, and one set of weights serves
    both. The turned frame turns the hits with the rest."""
    torch.manual_seed(3)
    batch = _place_batch(4)
    eyes = batch["hist"][:, -1:, 2].expand(4, 20, 3).clone()
    target = torch.cat([batch["surface"][:, None, :2] + torch.rand(4, 20, 2) * 0.6 - 0.3,
                        batch["surface"][:, None, 3:4].expand(4, 20, 1)], -1)
    eyes[..., 2] = 1.6
    gaze = torch.nn.functional.normalize(target - eyes, dim=-1)
    for frame in ("surface", "turned"):
        model = PlaceMDN(PlaceConfig(gaze=True, frame=frame)).eval()
        args = (batch["hist"], batch["otype"], batch["surface"], batch["plane"], batch["radius"], batch["others"])
        none = model(*args)
        off = model(*args, gaze, torch.zeros(4), eyes)
        on = model(*args, gaze, torch.ones(4), eyes)
        assert all(torch.allclose(a, b) for a, b in zip(none, off))
        assert not torch.allclose(none[1], on[1])
        assert (on[1].abs() <= batch["surface"][:, None, 4:6] / 2 + 1e-6).all()
    plain = PlaceMDN(PlaceConfig())
    assert PlaceMDN(PlaceConfig(gaze=True)).head[0].in_features == plain.head[0].in_features + 64


def test_frozen_encoder_stays_frozen():
    ae = MapAutoencoder(AutoencoderConfig())
    model = PlaceMDN(PlaceConfig(plane="transfer"))
    model.load_encoder(ae)
    before = {k: v.clone() for k, v in model.maps.state_dict().items()}
    others = {k: v.clone() for k, v in model.head.state_dict().items()}
    from affordance_predictor.affordance.place import mdn_loss

    fit(model, mdn_loss, _place_batch(64), None, TrainConfig(epochs=3, batch_size=16), progress=False)
    for k, v in model.maps.state_dict().items():
        assert torch.equal(v, before[k]), f"frozen encoder weight {k} changed"
    assert any(not torch.equal(v, others[k]) for k, v in model.head.state_dict().items())
    assert not model.train().maps.training, "the frozen encoder must stay in eval mode"
    with pytest.raises(ValueError):
        PlaceMDN(PlaceConfig(plane="conv")).load_encoder(ae)


def test_validity_and_penalty():
    batch = _place_batch(2)
    batch["others"][0, 0] = torch.tensor([0.0, 0.0, 0.1])
    uv = torch.tensor([[0.0, 0.0], [0.0, 0.0]])
    assert valid(uv, batch).tolist() == [False, True]
    assert valid(torch.tensor([[0.69, 0.0], [0.3, 0.0]]), batch).tolist() == [False, True]
    # Penalty: zero where the SDF clears the radius, positive where it does not.
    batch["plane"][0, 3] = -0.05
    logits, mu = torch.zeros(2, 7), torch.zeros(2, 7, 2)
    pen = sdf_penalty(logits, mu, batch)
    assert pen[0] == pytest.approx(0.09) and pen[1] == 0


def test_free_space_means_leave_room_for_the_object():
    g = torch.Generator().manual_seed(3)
    b, k, m = 64, 7, 5
    half = torch.full((b, 1, 2), 0.5)
    radius = torch.rand(b, generator=g) * 0.08 + 0.03
    others = torch.cat([torch.rand(b, m, 2, generator=g) - 0.5, torch.rand(b, m, 1, generator=g) * 0.08 + 0.03], -1)
    others[:, -2:, 2] = 0.0                                      # padding rows are ignored
    mu = (torch.rand(b, k, 2, generator=g) - 0.5).requires_grad_(True)
    out = free_space_means(mu, others, radius, half)
    assert (out.abs() <= 0.5 + 1e-6).all()
    d = torch.linalg.norm(out[:, :, None] - others[:, None, :, :2], dim=-1)
    need = others[:, None, :, 2] + radius[:, None, None]
    live = others[:, None, :, 2] > 0
    clear = ((d >= need - 1e-6) | ~live).all(-1)
    assert clear.float().mean() > 0.97, "means must mostly end clear of every footprint"
    before = torch.linalg.norm(mu[:, :, None] - others[:, None, :, :2], dim=-1)
    untouched = ((before >= need + FREE_SPACE_MARGIN_M) | ~live).all(-1)
    assert untouched.any() and torch.equal(out[untouched].detach(), mu[untouched].detach())
    out.sum().backward()
    assert torch.isfinite(mu.grad).all() and (mu.grad != 0).any()
    # One object in the way: the mean moves radially out to its edge plus the margin.
    one = free_space_means(torch.tensor([[[0.01, 0.0]]]), torch.tensor([[[0.0, 0.0, 0.1]]]), torch.tensor([0.05]),
                           torch.full((1, 1, 2), 0.5))
    assert one[0, 0].tolist() == pytest.approx([0.155, 0.0])


def test_free_space_model_needs_the_objects_on_the_surface():
    model = PlaceMDN(PlaceConfig(plane="none", free_space=True))
    batch = _place_batch(4)
    batch["others"][:, 0] = torch.tensor([0.0, 0.0, 0.2])
    with pytest.raises(ValueError, match="others"):
        model(batch["hist"], batch["otype"], batch["surface"], batch["plane"], batch["radius"])
    _, mu, _ = model(batch["hist"], batch["otype"], batch["surface"], batch["plane"], batch["radius"],
                     batch["others"])
    assert (torch.linalg.norm(mu, dim=-1) >= 0.2 + 0.04 - 1e-6).all()


def test_the_objects_on_the_surface_are_read_as_a_set():
    from affordance_predictor.affordance.place_model import others_features

    surface = torch.tensor([[0.0, 0.0, 0.0, 0.7, 1.2, 0.8, 1.0]])
    others = torch.zeros(1, 4, 3)
    others[0, 0] = torch.tensor([0.3, 0.2, 0.13])                # a plate
    others[0, 1] = torch.tensor([0.3, 0.5, 0.04])                # a cup beside it, 0.3 m away
    others[0, 3] = torch.tensor([-0.4, 0.0, 0.05])               # alone; row 2 pads
    feats, real = others_features(others, surface)
    assert real[0].tolist() == [True, True, False, True]
    assert feats[0, 0].tolist() == pytest.approx([0.3, 0.2, 0.5, 0.5, 0.13, 0.3, 0.04], abs=1e-6)
    assert feats[0, 3, 5].item() == pytest.approx(float(np.hypot(0.7, 0.2)), abs=1e-6)
    assert (feats[0, 2] == 0).all()
    # The model's answer does not depend on the order of the objects nor on padding rows.
    torch.manual_seed(2)
    model = PlaceMDN(PlaceConfig(plane="none", free_space=True, others_set=True)).eval()
    batch = _place_batch(1)
    batch["surface"] = surface
    shuffled = others[:, [3, 2, 0, 1]]
    outs = [model(batch["hist"], batch["otype"], surface, None, batch["radius"], o) for o in (others, shuffled)]
    for a, b in zip(*outs):
        assert torch.allclose(a, b, atol=1e-6)
    empty = model(batch["hist"], batch["otype"], surface, None, batch["radius"], torch.zeros(1, 4, 3))
    assert not torch.allclose(empty[0], outs[0][0]), "the objects there must change the mixture"
    with pytest.raises(ValueError, match="others"):
        model(batch["hist"], batch["otype"], surface, None, batch["radius"])


def test_kernel_means_from_the_surface_stay_on_its_scale():
    # Head outputs fixed: every kernel's mean is 0.3 m towards -u from its anchor.
    torch.manual_seed(4)
    batch = _place_batch(2)
    batch["hist"][:, :, :, :2] = torch.tensor([2.0, 2.2])       # surface centre (2.0, 2.2), yaw 0
    batch["hist"][:, :, -1, 0] = torch.tensor([[5.0], [2.1]])   # the carried object 3 m out, and over it
    means = {}
    for anchor in ("carried", "on_surface"):
        model = PlaceMDN(PlaceConfig(plane="none", anchor=anchor)).eval()
        last = model.head[-1]
        torch.nn.init.zeros_(last.weight)
        with torch.no_grad():
            last.bias.zero_()
            last.bias.view(-1, 5)[:, 1] = -0.6                  # out * 0.5 = -0.3 m in u
        means[anchor] = model(batch["hist"], batch["otype"], batch["surface"], None, batch["radius"])[1][..., 0]
    half = 1.4 / 2 - 0.04
    # From the object itself the offset is lost beyond the edge; from the surface's nearest point not.
    assert means["carried"][0].tolist() == pytest.approx([half] * 7)
    assert means["on_surface"][0].tolist() == pytest.approx([half - 0.3] * 7)
    # Over the surface both anchors are the object's own point.
    assert torch.allclose(means["carried"][1], means["on_surface"][1])
    assert means["on_surface"][1].tolist() == pytest.approx([0.1 - 0.3] * 7)
    with pytest.raises(ValueError, match="anchor"):
        PlaceConfig(anchor="wrist")


def test_tiny_training_lowers_the_loss():
    from affordance_predictor.affordance.place import mdn_loss

    torch.manual_seed(1)
    batch = _place_batch(256)
    # A learnable rule: the target is where the carried object points, clipped to the table.
    batch["target"] = (batch["hist"][:, -1, -1, :2] - torch.tensor([2.0, 2.2])).clamp(-0.6, 0.35)
    model = PlaceMDN(PlaceConfig(plane="conv"))
    result = fit(model, mdn_loss, batch, batch, TrainConfig(epochs=25, batch_size=64, lr=2e-3), progress=False)
    losses = [h["train_loss"] for h in result["history"]]
    assert losses[-1] < losses[0] - 1.0, losses


def test_grasp_heads_and_scorers():
    hist = torch.randn(4, 10, 5, 3)
    pos, otype = torch.randn(4, 3), torch.eye(4)
    g = GraspNet(GraspConfig(head="gaussian"))(hist, pos, otype)
    assert g["mu"].shape == (4, 3) and g["log_sigma"].shape == (4, 3)
    v = GraspNet(GraspConfig(head="vmf"))(hist, pos, otype)
    assert torch.allclose(v["direction"].norm(dim=-1), torch.ones(4)) and (v["kappa"] > 0).all()
    assert (v["distance"] >= 0).all()
    logits = ObjectScorer(ObjectConfig())(hist, torch.randn(4, 10, 3), torch.eye(4)[torch.randint(0, 4, (4, 10))])
    assert logits.shape == (4, 10)
    s = SurfaceScorer(SurfaceConfig())(torch.randn(4, 10, 6, 3), torch.eye(4), torch.rand(7, 7))
    assert s.shape == (4, 7)


@pytest.mark.parametrize("head", ["gaussian", "vmf"])
def test_grasp_heads_in_the_approach_frame_turn_with_the_room(head):
    # A room turned about the object: the history turned with it gives the answer turned with
    # it, and the Gaussian's density of a turned offset is unchanged. In world axes it is not.
    torch.manual_seed(3)
    hist, pos, otype = torch.randn(6, 10, 5, 3), torch.randn(6, 3), torch.eye(4)[torch.randint(0, 4, (6,))]
    yaw = torch.linspace(-2.5, 2.5, 6)
    turned = turn_z(hist - pos[:, None, None], yaw) + pos[:, None, None]
    offset = torch.randn(6, 3) * 0.1
    for frame, equal in (("approach", True), ("world", False)):
        model = GraspNet(GraspConfig(head=head, frame=frame)).eval()
        out, out_t = model(hist, pos, otype), model(turned, pos, otype)
        same = torch.allclose(turn_z(GraspNet.point(out), yaw), GraspNet.point(out_t), atol=1e-5)
        assert same == equal, frame
        if head == "gaussian":
            nll = gaussian_log_prob(GraspNet.density_frame(offset, out), GraspNet.density_frame(out["mu"], out),
                                    out["log_sigma"])
            nll_t = gaussian_log_prob(GraspNet.density_frame(turn_z(offset, yaw), out_t),
                                      GraspNet.density_frame(out_t["mu"], out_t), out_t["log_sigma"])
            assert torch.allclose(nll, nll_t, atol=1e-4) == equal, frame
    with pytest.raises(ValueError, match="frame must be one of"):
        GraspConfig(frame="object")
    assert GraspConfig().frame == "world"          # checkpoints without the key load as before


def test_an_object_head_in_the_approach_frame_scores_a_turned_room_the_same():
    # Every candidate seen from itself, turned to the person: the room turned about any point
    # gives the same logits. In world axes it does not.
    torch.manual_seed(4)
    hist, objects = torch.randn(3, 10, 5, 3), torch.randn(3, 6, 3)
    otypes = torch.eye(4)[torch.randint(0, 4, (3, 6))]
    centre, yaw = torch.randn(3, 1, 3), torch.tensor([0.9, -1.3, 2.8])
    turned_hist = turn_z(hist - centre[:, None], yaw) + centre[:, None]
    turned_objects = turn_z(objects - centre, yaw) + centre
    for frame, equal in (("approach", True), ("world", False)):
        model = ObjectScorer(ObjectConfig(frame=frame)).eval()
        same = torch.allclose(model(hist, objects, otypes), model(turned_hist, turned_objects, otypes), atol=1e-5)
        assert same == equal, frame
    with pytest.raises(ValueError, match="frame must be one of"):
        ObjectConfig(frame="surface")


def test_checkpoints_carry_config_and_fail_clearly(tmp_path):
    model = GraspNet(GraspConfig(head="vmf"))
    path = tmp_path / "g.pt"
    save_checkpoint(path, "grasp_net", {"head": "vmf"}, model.state_dict())
    ckpt = load_checkpoint(path, "grasp_net")
    again = GraspNet(GraspConfig(**ckpt["config"]))
    again.load_state_dict(ckpt["state_dict"])
    with pytest.raises(CheckpointError, match="expected 'place_mdn'"):
        load_checkpoint(path, "place_mdn")
    with pytest.raises(CheckpointError, match="not found"):
        load_checkpoint(tmp_path / "none.pt")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"\x00garbage")
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        load_checkpoint(bad)


def test_training_resumes(tmp_path):
    from affordance_predictor.affordance.place import mdn_loss

    batch = _place_batch(64)
    ckpt = tmp_path / "state.pt"
    torch.manual_seed(0)
    m1 = PlaceMDN(PlaceConfig(plane="none"))
    fit(m1, mdn_loss, batch, None, TrainConfig(epochs=2, batch_size=16), checkpoint=ckpt, kind="place_mdn",
        progress=False)
    r = fit(m1, mdn_loss, batch, None, TrainConfig(epochs=4, batch_size=16), checkpoint=ckpt, kind="place_mdn",
            resume=True, progress=False)
    assert [h["epoch"] for h in r["history"]] == [1, 2, 3, 4]


def test_calibration_error():
    from affordance_predictor.affordance.evaluate import calibration_error

    # Ten predictions at confidence 0.7, seven of them right: calibrated.
    prob = torch.tensor([[0.7, 0.3]] * 10)
    truth = torch.tensor([0] * 7 + [1] * 3)
    assert calibration_error(prob, truth) == pytest.approx(0.0, abs=1e-6)
    # Half at 0.9 and half right (off by 0.4), half at 0.6 and all right (off by 0.4): 0.4.
    prob = torch.tensor([[0.9, 0.1]] * 4 + [[0.4, 0.6]] * 4)
    truth = torch.tensor([0, 0, 1, 1, 1, 1, 1, 1])
    assert calibration_error(prob, truth) == pytest.approx(0.4, abs=1e-6)
    # Confidence 1.0 falls in the top bin.
    assert calibration_error(torch.tensor([[1.0, 0.0]]), torch.tensor([1])) == pytest.approx(1.0)


def test_evaluation_people_held_out_or_all():
    from affordance_predictor.affordance.dataset import Arrays
    from affordance_predictor.affordance.evaluate import _test_people

    arrays = Arrays({"person": np.array([1, 1, 2, 3, 4, 4, 5])})
    train, test = _test_people(arrays, "held-out")
    assert list(train) == [1, 2, 3] and list(test) == [4, 5]
    train, test = _test_people(arrays, "all")
    assert list(train) == [1, 2, 3] and test == [1, 2, 3, 4, 5]
    with pytest.raises(ValueError, match="held-out"):
        _test_people(arrays, "everyone")


def test_gaze_rank_says_which_candidate_the_eyes_meet_best():
    """Per span of newest steps (0.5 s, 1 s, 2 s), the share of steps at which a candidate's
    cosine is within the tolerance of the best real one's: levels of one shelf share it, a
    padded candidate neither counts nor takes it, and a window without gaze reads zero."""
    from affordance_predictor.affordance.frames import GAZE_RANK_TOL, gaze_rank_features

    table = [0.7] * 20
    shelf = [0.5] * 14 + [0.99] * 6                   # the eyes settle on the shelf in the newest 0.6 s
    level = [0.5] * 14 + [0.99 - GAZE_RANK_TOL / 2] * 6
    padded = [1.0] * 20                               # a copy that is not a candidate
    cos = torch.tensor([[table, shelf, level, padded]])
    mask = torch.tensor([[True, True, True, False]])
    f = gaze_rank_features(cos, torch.ones(1), mask)
    assert f.shape == (1, 4, 3)
    assert torch.allclose(f[0, 1], torch.tensor([1.0, 0.6, 0.3])) and torch.allclose(f[0, 2], f[0, 1])
    assert torch.allclose(f[0, 0], torch.tensor([0.0, 0.4, 0.7])) and torch.equal(f[0, 3], torch.zeros(3))
    assert gaze_rank_features(cos, torch.ones(1))[0, 3].eq(1.0).all()     # unmasked, the copy wins
    assert torch.equal(gaze_rank_features(cos, torch.zeros(1), mask), torch.zeros(1, 4, 3))


def test_gaze_reach_says_where_the_gaze_comes_down():
    """Per step, the closeness of the point where the gaze ray meets a candidate's plane from above
    to its rectangle (1 inside, falling to 0 at GAZE_REACH_CAP_M), and that less the best other
    real candidate's: eyes passing over a big table towards a shelf behind it come down beyond the
    table's far edge and on the shelf, so the shelf reads nearer; a padded candidate, a plane the
    ray does not come down on, and a window without gaze read zero."""
    from affordance_predictor.affordance.frames import GAZE_REACH_CAP_M, gaze_reach_features

    # x y yaw height size_u size_v is_table: a 2 x 1 m table at 0.7 m, a shelf level at 0.3 m
    # whose front edge is 1.5 m beyond the table's far edge, and a level above the eyes.
    table = [0.0, 0.0, 0.0, 0.7, 2.0, 1.0, 1.0]
    shelf = [2.5 + 0.2, 0.0, 0.0, 0.3, 0.4, 1.0, 0.0]
    high = [2.7, 0.0, 0.0, 1.9, 0.4, 1.0, 0.0]
    surfaces = torch.tensor([[table, shelf, high, table]])
    mask = torch.tensor([[True, True, True, False]])
    eyes = torch.tensor([[[-1.5, 0.0, 1.6]]])
    aim = torch.tensor([2.55, 0.0, 0.3]) - eyes[0, 0]          # a point 0.05 m inside the shelf's front edge
    gaze = (aim / aim.norm())[None, None]
    f = gaze_reach_features(eyes, gaze, torch.ones(1), surfaces, mask)
    assert f.shape == (1, 4, 2)
    # Where the ray crosses the table's height: the eyes' height above it over the descent per metre.
    x_table = -1.5 + (1.6 - 0.7) / (1.3 / 4.05)
    assert torch.allclose(f[0, 0, 0], torch.tensor(1.0 - (x_table - 1.0) / GAZE_REACH_CAP_M), atol=1e-4)
    assert f[0, 1, 0] == 1.0 and f[0, 2, 0] == 0.0 and torch.equal(f[0, 3], torch.zeros(2))
    assert torch.allclose(f[0, 1, 1], 1.0 - f[0, 0, 0]) and torch.allclose(f[0, 0, 1], f[0, 0, 0] - 1.0)
    assert torch.allclose(f[0, 2, 1], torch.tensor(-1.0))
    assert torch.equal(gaze_reach_features(eyes, gaze, torch.zeros(1), surfaces, mask), torch.zeros(1, 4, 2))
    # One room's surfaces for every window, no padding: the padded copy of the table is a candidate.
    g = gaze_reach_features(eyes, gaze, torch.ones(1), surfaces[0])
    assert torch.allclose(g[0, 3], g[0, 0])


@pytest.mark.parametrize("extra", [{}, {"gaze_rank": True}, {"gaze_reach": True}])
def test_surface_head_scores_each_windows_own_candidates(extra):
    """Windows of rooms with different numbers of surfaces go in one batch: each window's logits
    for its real candidates equal those of its room's table alone, padded ones are masked out,
    and the gaze features (also which candidate the gaze meets best, and how near to each it comes
    down) do not depend on the padding."""
    torch.manual_seed(0)
    scorer = SurfaceScorer(SurfaceConfig(gaze=True, **extra)).eval()
    hist, otype = torch.randn(3, 10, 6, 3), torch.eye(4)[:3]
    gaze = torch.nn.functional.normalize(torch.randn(3, 20, 3) - torch.tensor([0.0, 0.0, 1.0]), dim=-1)
    eyes, on = torch.randn(3, 20, 3) + torch.tensor([0.0, 0.0, 1.6]), torch.tensor([True, True, False])
    rooms = [torch.rand(5, 7), torch.rand(3, 7), torch.rand(4, 7)]
    width = 5
    padded = torch.stack([torch.cat([r, r[:1].expand(width - len(r), 7)]) for r in rooms])
    mask = torch.stack([torch.arange(width) < len(r) for r in rooms])
    with torch.no_grad():
        both = scorer(hist, otype, padded, gaze, on, eyes, mask=mask)
        for k, room in enumerate(rooms):
            alone = scorer(hist[k:k + 1], otype[k:k + 1], room, gaze[k:k + 1], on[k:k + 1], eyes[k:k + 1])
            assert torch.allclose(both[k, :len(room)], alone[0], atol=1e-5)
            assert (both[k, len(room):] < -1e3).all()
    probs = torch.softmax(both, -1)
    assert torch.allclose(probs.sum(-1), torch.ones(3)) and (probs[~mask] < 1e-30).all()


def test_the_eye_in_head_cues_say_how_far_the_eyes_turn_from_the_head():
    """The yaw of the gaze from the head's horizontal head-to-eyes direction (cosine, signed
    sine) and the 3-D cosine, per step; zero for a window without gaze. A surface head that
    reads them answers to where the eyes point within the head, with the world gaze the same."""
    from affordance_predictor.affordance.frames import EYES, HEAD, gaze_in_head_features

    hist = torch.zeros(2, 3, 6, 3)
    hist[:, :, EYES] = torch.tensor([0.08, 0.0, 0.12])                   # head faces +x, eyes above
    yaw = torch.tensor([0.0, np.pi / 6, -np.pi / 2])                     # straight, 30 deg left, right
    gaze = torch.stack([torch.cos(yaw), torch.sin(yaw), torch.zeros(3)], -1).expand(2, 3, 3)
    older = torch.tensor([0.0, 0.0, -1.0]).expand(2, 4, 3)              # before the history: not read
    f = gaze_in_head_features(hist, torch.cat([older, gaze], 1), torch.tensor([1.0, 0.0]))
    assert HEAD != EYES and hist[:, :, HEAD].abs().sum() == 0
    assert f.shape == (2, 9)
    assert torch.allclose(f[0, :3], torch.cos(yaw), atol=1e-6) and torch.allclose(f[0, 3:6], torch.sin(yaw), atol=1e-6)
    assert torch.allclose(f[0, 6:], torch.cos(yaw) * 0.08 / np.hypot(0.08, 0.12), atol=1e-6)
    assert torch.equal(f[1], torch.zeros(9))

    torch.manual_seed(0)
    scorer = SurfaceScorer(SurfaceConfig(gaze=True, gaze_in_head=True)).eval()
    hist, otype, room = torch.randn(1, 10, 6, 3), torch.eye(4)[:1], torch.rand(4, 7)
    g = torch.nn.functional.normalize(torch.randn(1, 20, 3) - torch.tensor([0.0, 0.0, 1.0]), dim=-1)
    e = torch.randn(1, 20, 3) + torch.tensor([0.0, 0.0, 1.6])
    turned = hist.clone()
    turned[:, :, EYES, :2] = 2 * turned[:, :, HEAD, :2] - turned[:, :, EYES, :2]   # the head faces the other way
    assert SurfaceScorer(SurfaceConfig(gaze=True)).net[0].in_features == scorer.net[0].in_features - 30
    with torch.no_grad():
        change = scorer(turned, otype, room, g, torch.ones(1), e) - scorer(hist, otype, room, g, torch.ones(1), e)
        scorer.net[0].weight[:, -30:] = 0.0                              # the cues are the last columns
        without = scorer(turned, otype, room, g, torch.ones(1), e) - scorer(hist, otype, room, g, torch.ones(1), e)
    assert (change - without).abs().max() > 1e-3


def test_surface_head_reads_the_task_context_and_serves_it_unknown():
    from affordance_predictor.affordance.place_model import context_features

    surfaces = torch.zeros(2, 3, 7)
    surfaces[:, 0, 6] = 1.0                                   # candidate 0 is the table
    f = context_features(torch.tensor([[0, 2], [-1, 1]]), surfaces, 2)
    assert f.shape == (2, 3, 6)
    # Window 0: picked up from the table, the last placement on candidate 2.
    assert f[0, :, 0].tolist() == [1, 0, 0] and f[0, :, 1].tolist() == [1, 1, 1] and f[0, :, 2].tolist() == [1, 1, 1]
    assert f[0, :, 3].tolist() == [0, 0, 1] and f[0, :, 4].tolist() == [1, 1, 1] and f[0, :, 5].tolist() == [0, 0, 0]
    # Window 1: where it came from is not known (all zero), the last placement on a shelf.
    assert f[1, :, :3].abs().sum() == 0 and f[1, :, 3].tolist() == [0, 1, 0] and f[1, :, 5].tolist() == [0, 0, 0]
    assert torch.equal(context_features(None, surfaces[0], 2), torch.zeros(2, 3, 6))
    torch.manual_seed(0)
    scorer = SurfaceScorer(SurfaceConfig(context=True, dropout=0.0)).eval()
    hist, otype, table = torch.randn(2, 10, 6, 3), torch.eye(4)[:2], torch.rand(3, 7)
    context = torch.tensor([[0, 2], [1, 0]])
    known = scorer(hist, otype, table, context=context)
    unknown = scorer(hist, otype, table)
    assert known.shape == unknown.shape == (2, 3) and not torch.allclose(known, unknown)
    assert torch.equal(unknown, scorer(hist, otype, table, context=torch.full((2, 2), -1)))
    # Training hides the context of a share of the windows (all of them at a share of 1).
    scorer.train()
    scorer.config.context_dropout = 1.0
    assert torch.equal(scorer(hist, otype, table, context=context), unknown)
    scorer.config.context_dropout = 0.0
    assert torch.equal(scorer(hist, otype, table, context=context), known)


def test_surface_heads_averaged_into_one_checkpoint(tmp_path, capsys, monkeypatch):
    """`train heads --average` writes one surface head whose probabilities are the mean of its
    members' (padded candidates stay masked), which load_model rebuilds like any surface head;
    an average given counts as its members; heads that read different inputs are refused."""
    from affordance_predictor.cli.main import main
    from affordance_predictor.models import load_model, save_checkpoint

    torch.manual_seed(0)
    heads = [SurfaceScorer(SurfaceConfig(gaze=True, gaze_in_head=True)).eval(),
             SurfaceScorer(SurfaceConfig(gaze=True, gaze_in_head=True, gaze_rank=True)).eval()]
    paths = []
    for i, h in enumerate(heads):
        paths.append(tmp_path / f"m{i}" / "place_surface_gaze.pt")
        save_checkpoint(paths[-1], "place_surface", asdict(h.config), h.state_dict())
    assert main(["train", "heads", "--average", *map(str, paths), "--out", str(tmp_path / "mean")]) == 0
    mean = load_model(tmp_path / "mean" / "place_surface_gaze.pt", "place_surface")
    assert mean.config.gaze and not mean.config.gaze_rank            # what it reads: the first member's config
    hist, otype = torch.randn(2, 10, 6, 3), torch.eye(4)[:2]
    gaze = torch.nn.functional.normalize(torch.randn(2, 20, 3) - torch.tensor([0.0, 0.0, 1.0]), dim=-1)
    eyes, on = torch.randn(2, 20, 3) + torch.tensor([0.0, 0.0, 1.6]), torch.tensor([True, False])
    surfaces = torch.rand(2, 5, 7)
    mask = torch.tensor([[True, True, True, True, True], [True, True, True, False, False]])
    with torch.no_grad():
        want = torch.stack([torch.softmax(h(hist, otype, surfaces, gaze, on, eyes, mask=mask), -1) for h in heads])
        got = mean(hist, otype, surfaces, gaze, on, eyes, mask=mask)
    assert torch.allclose(torch.softmax(got, -1), want.mean(0), atol=1e-6)
    assert (got[1, 3:] < -1e3).all() and not torch.allclose(want[0], want[1])
    # The features the members read alike are computed once a call, the rank columns once too.
    calls = {"gaze": 0, "rank": 0}

    def counted(name, fn):
        def wrapped(*a, **k):
            calls[name] += 1
            return fn(*a, **k)
        return wrapped
    monkeypatch.setattr(place_model, "surface_gaze_features", counted("gaze", place_model.surface_gaze_features))
    monkeypatch.setattr(place_model, "gaze_rank_features", counted("rank", place_model.gaze_rank_features))
    with torch.no_grad():
        again = mean(hist, otype, surfaces, gaze, on, eyes, mask=mask)
    assert calls == {"gaze": 1, "rank": 1} and torch.equal(again, got)
    plain = tmp_path / "plain.pt"
    save_checkpoint(plain, "place_surface", asdict(SurfaceConfig()), SurfaceScorer(SurfaceConfig()).state_dict())
    capsys.readouterr()
    assert main(["train", "heads", "--average", str(paths[0]), str(plain), "--out", str(tmp_path / "bad")]) != 0
    assert "read different inputs cannot be averaged: ['gaze']" in capsys.readouterr().err
    # An average among those given counts as its members: the mean of two and a third head make a mean of three.
    third = SurfaceScorer(SurfaceConfig(gaze=True, gaze_in_head=True, gaze_rank=True, hidden=32)).eval()
    save_checkpoint(tmp_path / "m2.pt", "place_surface", asdict(third.config), third.state_dict())
    assert main(["train", "heads", "--average", str(tmp_path / "mean" / "place_surface_gaze.pt"),
                 str(tmp_path / "m2.pt"), "--out", str(tmp_path / "three.pt")]) == 0
    three = load_model(tmp_path / "three.pt", "place_surface")
    assert len(three.members) == 3 and three.members[2].config.hidden == 32
    with torch.no_grad():
        want3 = torch.cat([want, torch.softmax(third(hist, otype, surfaces, gaze, on, eyes, mask=mask), -1)[None]])
        got3 = three(hist, otype, surfaces, gaze, on, eyes, mask=mask)
    assert torch.allclose(torch.softmax(got3, -1), want3.mean(0), atol=1e-6)
    assert not torch.allclose(got3, got, atol=1e-4)
    assert main(["train", "heads", "--average", *map(str, paths), "--variants", "surface", "--out",
                 str(tmp_path / "bad")]) != 0
    assert "--average trains nothing, so --variants would do nothing" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()

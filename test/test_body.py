"""The human body model: URDF conventions, proportions, Pinocchio FK and the torch path."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import torch

from affordance_predictor.body import KEY_JOINTS, HumanBody, TorchFK, moving_joint_names, shipped_urdf_path
from affordance_predictor.body.skeleton import BALL_JOINTS, scale_for_height
from affordance_predictor.body.urdf import human_urdf
from conftest import assert_close


def random_states(body: HumanBody, rng, n: int) -> np.ndarray:
    q = rng.uniform(body.lower, body.upper, size=(n, body.nq))
    q[:, :3] = rng.uniform(-2.0, 2.0, size=(n, 3))
    return q


def test_shipped_urdf_is_the_generators_output():
    assert shipped_urdf_path().read_text() == human_urdf(), (
        "resources/human.urdf is stale: run python -m affordance_predictor.body.urdf "
        "affordance_predictor/resources/human.urdf")


def test_joint_layout_follows_mogaze(body):
    assert len(body.joint_names) == 66
    assert body.joint_names[:6] == ["baseTransX", "baseTransY", "baseTransZ", "baseRotX", "baseRotY", "baseRotZ"]
    assert body.joint_names == moving_joint_names()
    assert len(BALL_JOINTS) == 20
    # Every ball joint but the pelvis has its three segment-length joints.
    assert len(body.scale_joint_names) == 19 * 3
    assert all(n.split("Trans")[0] in dict(BALL_JOINTS) for n in body.scale_joint_names)


@pytest.mark.parametrize("height", [1.55, 1.75, 1.95])
def test_standing_proportions(height):
    body = HumanBody.for_height(height)
    q = body.neutral()
    p = dict(zip(["headTop", "lShoulder", "rElbow", "rWrist", "lHip", "lKnee", "rAnkle", "lHeel", "eyes"],
                 body.positions(q, ["headTop", "lShoulder", "rElbow", "rWrist", "lHip", "lKnee", "rAnkle",
                                    "lHeel", "eyes"])[0]))
    # Drillis & Contini landmark heights (fraction of H), within 1 % of H.
    expected = {"headTop": 1.0, "lShoulder": 0.818, "rElbow": 0.630, "rWrist": 0.485, "lHip": 0.530,
                "lKnee": 0.285, "rAnkle": 0.039, "lHeel": 0.0, "eyes": 0.936}
    for link, frac in expected.items():
        assert abs(p[link][2] - frac * height) <= 0.01 * height, (link, p[link][2], frac * height)
    assert abs((p["lShoulder"][1] * 2) - 0.259 * height) < 1e-9
    assert p["lShoulder"][1] > 0 > p["rWrist"][1], "left must be +y when facing +x"


def test_set_scale_changes_segment_lengths(body):
    other = HumanBody.from_urdf()
    q = other.neutral()
    before = other.positions(q, ["rElbow", "rWrist"])[0]
    other.set_scale({"rWristTransZ": -0.30})
    after = other.positions(q, ["rElbow", "rWrist"])[0]
    assert_close(after[0], before[0], 1e-12, "elbow unchanged")
    assert abs(np.linalg.norm(after[1] - after[0]) - 0.30) < 1e-12
    with pytest.raises(KeyError, match="unknown scale joints"):
        other.set_scale({"noSuchTransX": 0.1})
    with pytest.raises(ValueError, match="not finite"):
        other.set_scale({"rWristTransZ": float("nan")})


def test_positions_shapes_and_errors(body, rng):
    q = random_states(body, rng, 7)
    assert body.positions(q, KEY_JOINTS).shape == (7, 9, 3)
    assert body.positions(q[0], "rWrist").shape == (1, 1, 3)
    with pytest.raises(ValueError, match=r"shape \(N, 66\)"):
        body.positions(np.zeros((3, 65)), ["rWrist"])
    with pytest.raises(KeyError, match="unknown link"):
        body.positions(q, ["rHandle"])


def test_base_moves_the_whole_body(body):
    q = body.neutral()
    moved = q.copy()
    moved[:3] += [1.0, -2.0, 0.5]
    moved[5] = np.pi / 2  # yaw: now facing +y, left side towards -x
    p0 = body.positions(q, ["lShoulder"])[0, 0]
    p1 = body.positions(moved, ["lShoulder"])[0, 0]
    assert_close(p1, [1.0 - p0[1], -2.0 + p0[0], p0[2] + 0.5], 1e-12, "rigid base motion")


def test_torch_fk_equals_pinocchio(body, rng):
    q = random_states(body, rng, 2000)
    links = body.link_names
    fk = TorchFK(body, links)
    ours = fk(torch.from_numpy(q)).numpy()
    assert_close(ours, body.positions(q, links), 1e-6, "torch FK vs Pinocchio, all links")


def test_torch_fk_after_rescaling_and_float32(rng):
    body = HumanBody.for_height(1.62)
    q = random_states(body, rng, 50)
    fk = TorchFK(body, KEY_JOINTS)
    assert_close(fk(torch.from_numpy(q)).numpy(), body.positions(q, KEY_JOINTS), 1e-6, "rescaled body")
    assert_close(fk(torch.from_numpy(q).float()).double().numpy(), body.positions(q, KEY_JOINTS), 1e-4, "float32")


def test_torch_fk_gradients_match_finite_differences(body, rng):
    fk = TorchFK(body, ["rWrist", "lAnkle"])
    q = torch.from_numpy(random_states(body, rng, 3)).requires_grad_(True)
    assert torch.autograd.gradcheck(fk, (q,), eps=1e-6, atol=1e-6)


def test_pinocchio_jacobian_matches_torch_and_finite_differences(body, rng):
    q = random_states(body, rng, 4)
    jac = body.jacobians(q, "rWrist")                     # (4, 3, 66)
    fk = TorchFK(body, ["rWrist"])
    for n in range(len(q)):
        jt = torch.autograd.functional.jacobian(lambda x: fk(x[None])[0, 0], torch.from_numpy(q[n])).numpy()
        assert_close(jac[n], jt, 1e-9, "Pinocchio vs autograd Jacobian")
        eps = 1e-6
        fd = np.stack([(body.positions(q[n] + eps * e, "rWrist") - body.positions(q[n] - eps * e, "rWrist"))[0, 0]
                       / (2 * eps) for e in np.eye(body.nq)], -1)
        assert_close(jac[n], fd, 1e-6, "Jacobian vs central differences")


MINIMAL_MOGAZE_STYLE = """<?xml version="1.0"?>
<robot name="arm_only">
  <link name="world"/><link name="a"/><link name="b"/><link name="c"/><link name="d"/><link name="hand"/>
  <joint name="baseTransX" type="prismatic"><parent link="world"/><child link="a"/><axis xyz="1 0 0"/>
    <limit lower="-5" upper="5" effort="1" velocity="1"/></joint>
  <joint name="shoulderRotY" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="elbowTransZ" type="prismatic"><parent link="b"/><child link="c"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="elbowRotY" type="revolute"><parent link="c"/><child link="d"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="hand_fixed" type="fixed"><parent link="d"/><child link="hand"/><origin xyz="0 0 -0.25"/></joint>
</robot>
"""


def test_any_mogaze_style_urdf_loads(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(MINIMAL_MOGAZE_STYLE)
    arm = HumanBody.from_urdf(path)
    assert arm.joint_names == ["baseTransX", "shoulderRotY", "elbowRotY"]
    assert arm.scale_joint_names == ["elbowTransZ"]
    arm.set_scale({"elbowTransZ": -0.3})
    p = arm.positions(np.array([[0.5, np.pi / 2, 0.0]]), ["hand"])[0, 0]
    # Shoulder pitched +90 deg about y: the arm that pointed down (-z) now points along -x.
    assert_close(p, [0.5 - 0.55, 0.0, 0.0], 1e-12, "hand of the hand-made arm")
    fk = TorchFK(arm, ["hand"])
    q = torch.tensor([[0.1, 0.4, -0.7]], dtype=torch.float64)
    assert_close(fk(q).numpy(), arm.positions(q.numpy(), ["hand"]), 1e-12, "torch FK on another URDF")


def test_bad_urdf_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="URDF not found"):
        HumanBody.from_urdf(tmp_path / "missing.urdf")
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(ValueError, match="not a loadable URDF"):
        HumanBody.from_urdf(broken)
    continuous = tmp_path / "continuous.urdf"
    continuous.write_text(MINIMAL_MOGAZE_STYLE.replace('name="elbowRotY" type="revolute"',
                                                       'name="elbowRotY" type="continuous"'))
    with pytest.raises(ValueError, match="only 1-DoF joints"):
        HumanBody.from_urdf(continuous)


def test_scale_for_height_is_linear():
    a, b = scale_for_height(1.5), scale_for_height(1.8)
    assert set(a) == set(b)
    for name in a:
        assert abs(b[name] - a[name] * 1.8 / 1.5) < 1e-12
    with pytest.raises(ValueError, match="metres"):
        scale_for_height(175.0)


def test_joint_limits_hold_a_natural_pose(body):
    q = body.neutral()
    assert np.all(q >= body.lower) and np.all(q <= body.upper)
    idx = body.state_indices(["rKneeRotY", "rHipRotY", "rElbowRotY"])
    assert body.upper[idx[0]] > np.radians(120), "knee flexes (positive RotY)"
    assert body.lower[idx[1]] < -np.radians(100), "hip flexes (negative RotY)"
    assert body.lower[idx[2]] < -np.radians(130), "elbow flexes (negative RotY)"
    # Knee flexion moves the ankle backwards (-x) when standing facing +x.
    bent = q.copy()
    bent[idx[0]] = np.radians(60)
    assert body.positions(bent, "rAnkle")[0, 0, 0] < body.positions(q, "rAnkle")[0, 0, 0] - 0.1
    assert isinstance(body.model, pin.Model)


def _mogaze_style(text: str) -> str:
    """Our URDF in the naming of MoGaze's own (humoro data/human.urdf): every link named like
    the joint above it, the root link 'base', no fixed joints (so no end frames)."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(text)
    fixed = [j for j in root.findall("joint") if j.get("type") == "fixed"]
    gone = {j.find("child").get("link") for j in fixed}
    for j in fixed:
        root.remove(j)
    for link in list(root.findall("link")):
        if link.get("name") in gone:
            root.remove(link)
    rename = {"world": "base"}
    rename.update({j.find("child").get("link"): j.get("name") for j in root.findall("joint")})
    for link in root.findall("link"):
        link.set("name", rename[link.get("name")])
    for j in root.findall("joint"):
        for tag in ("parent", "child"):
            j.find(tag).set("link", rename[j.find(tag).get("link")])
    return ET.tostring(root, encoding="unicode")


def test_a_mogaze_style_urdf_loads_with_equal_kinematics(tmp_path):
    from affordance_predictor.body.skeleton import BALL_JOINTS, END_FRAMES, scale_for_height
    from affordance_predictor.body.urdf import human_urdf

    path = tmp_path / "human.urdf"
    path.write_text(_mogaze_style(human_urdf()))
    mogaze, ours = HumanBody.from_urdf(path), HumanBody.from_urdf()
    assert mogaze.joint_names == ours.joint_names and len(mogaze.scale_joint_names) == len(ours.scale_joint_names)
    scale = scale_for_height(1.63)
    mogaze.set_scale(scale)
    ours.set_scale(scale)
    q = np.random.default_rng(7).uniform(-0.6, 0.6, (10, 66))
    q[:, 2] += 0.9
    segments = [s for s, _ in BALL_JOINTS]
    assert np.abs(mogaze.positions(q, segments) - ours.positions(q, segments)).max() < 1e-6
    # Its own link names work as well (the segment link is the last rotation's).
    assert np.abs(mogaze.positions(q, ["rWristRotZ_link"]) - ours.positions(q, ["rWrist"])).max() < 1e-9
    # The end frames our models read (eyes, hands, heels) are added at the skeleton's offsets.
    assert set(END_FRAMES) <= set(mogaze.link_names)
    assert np.abs(mogaze.positions(q, list(END_FRAMES)) - ours.positions(q, list(END_FRAMES))).max() < 1e-6

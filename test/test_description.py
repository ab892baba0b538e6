"""/human_description: the measured body as a URDF with visuals, and the links a planner checks."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from affordance_predictor.body import HumanBody
from affordance_predictor.body.description import bones, description_urdf, radius_of, view_links
from affordance_predictor.body.skeleton import BALL_JOINTS, END_FRAMES, scale_for_height


def _short_body() -> HumanBody:
    body = HumanBody.from_urdf()
    body.set_scale(scale_for_height(1.58))
    return body


def test_description_has_the_measured_lengths_as_fixed_offsets_and_equal_kinematics():
    body = _short_body()
    text = description_urdf(body)
    described = HumanBody(pin.buildModelFromXML(text), source="description")
    # Only the moving joints are left (the segment lengths are origins now), in the same order.
    assert described.scale_joint_names == [] and described.joint_names == body.joint_names
    links = [n for n, _ in view_links(body)]
    q = np.random.default_rng(3).uniform(-0.6, 0.6, (8, body.nq))
    q[:, 2] += 0.9
    assert np.abs(body.positions(q, links) - described.positions(q, ["human_" + n for n in links])).max() < 1e-9
    # Another person: other lengths, another description.
    tall = HumanBody.for_height(1.95)
    assert description_urdf(tall) != text


def test_every_link_is_prefixed_and_every_segment_has_a_visual():
    body = _short_body()
    root = ET.fromstring(description_urdf(body, prefix="person1_"))
    links = {link.get("name"): link for link in root.iter("link")}
    assert all(name.startswith("person1_") for name in links)
    assert "person1_root" in links and "world" not in links
    for segment, _ in BALL_JOINTS:
        visuals = links[f"person1_{segment}"].findall("visual")
        assert visuals, segment
        shapes = {v.find("geometry")[0].tag for v in visuals}
        assert "sphere" in shapes, segment
    # A bone (cylinder) for every segment with a child: the upper arm runs to the elbow.
    upper_arm = [v for v in links["person1_rShoulder"].findall("visual") if v.find("geometry")[0].tag == "cylinder"]
    offset = np.array([body.scale[f"rElbowTrans{a}"] for a in "XYZ"])
    length = float(upper_arm[0].find("geometry")[0].get("length"))
    assert len(upper_arm) == 1 and abs(length - np.linalg.norm(offset)) < 1e-6
    # Joints keep the names the skeleton and the prediction carry; end frames are fixed.
    joints = {j.get("name"): j.get("type") for j in root.iter("joint")}
    assert set(body.joint_names) <= set(joints) and joints["person1_rHand_fixed"] == "fixed"
    assert not any("Trans" in n and not n.startswith("base") for n in joints)


def test_view_links_cover_segments_and_end_frames_with_bones_between_them():
    body = HumanBody.from_urdf()
    links = view_links(body)
    names = [n for n, _ in links]
    assert set(names) == {s for s, _ in BALL_JOINTS} | set(END_FRAMES)
    assert all(0.02 <= r <= 0.15 for _, r in links) and radius_of("rWrist") < radius_of("torso")
    pairs = {(names[a], names[b]) for a, b in bones(body)}
    assert {("rShoulder", "rElbow"), ("rElbow", "rWrist"), ("rWrist", "rHand"), ("pelvis", "lHip"),
            ("torso", "neck")} <= pairs
    # A tree: one bone into every link but the pelvis.
    assert len(pairs) == len(names) - 1 and "pelvis" not in {b for _, b in pairs}

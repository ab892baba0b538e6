"""The path model (where the body goes when no goal conditions the prediction): its online
inputs are its training tensors, the shipped model corrects VRED's base on an unseen person,
and the predictor cycle applies it only where no goal conditions the prediction."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from affordance_predictor.body import HumanBody
from affordance_predictor.data import load_session, write_session
from affordance_predictor.data.history import HISTORY, PATH_BASE, PATH_STEPS, STEP, surface_table
from affordance_predictor.data.windows import SessionView
from affordance_predictor.models import load_model
from affordance_predictor.motion.frames import reference, to_local, to_world
from affordance_predictor.motion.goal import DEFAULTS
from affordance_predictor.motion.path import _tensors, path_errors, path_samples, without_gaze
from affordance_predictor.motion.path_model import apply_path, path_profile, predict_path, run_path
from affordance_predictor.online.cycle import PredictorCycle
from affordance_predictor.resources import weights_dir
from affordance_predictor.scene import load_scene
from affordance_predictor.sim.person import sample_people
from affordance_predictor.sim.session import simulate_session


@pytest.fixture(scope="module")
def unseen(tmp_path_factory):
    """Two minutes of a person and a seed that no shipped model has seen, and its path samples."""
    scene = load_scene()
    session = simulate_session(scene, sample_people(1, 23)[0], 2.0, seed=23)
    out = tmp_path_factory.mktemp("path")
    write_session(out, session)
    body = HumanBody.from_urdf()
    view = SessionView.build(load_session(out, 1, joint_names=body.joint_names), scene, body)
    vred = load_model(weights_dir() / "motion_vred.pt", "motion_vred")
    samples = {**path_samples(view, vred), "table": surface_table(scene)}
    return scene, view, samples


def test_profile_spreads_the_corrections_over_the_horizon():
    w = path_profile(30)
    assert w.shape == (30, 3)
    for k, step in enumerate(PATH_STEPS):
        assert w[step - 1] == pytest.approx(np.eye(3)[k])
    assert w[4] == pytest.approx([0.5, 0.0, 0.0]) and w[24] == pytest.approx([0.0, 0.5, 0.5])
    future = np.zeros((30, 66))
    out = apply_path(future, np.array([[0.1, 0.0, 0.0], [0.2, -0.1, 0.1], [0.4, -0.2, 0.3]]))
    assert out[29, [0, 1, 5]] == pytest.approx([0.4, -0.2, 0.3]) and out[14, 0] == pytest.approx(0.15)
    assert not out[:, 6:].any() and not out[:, 2:5].any()


def test_the_cycle_computes_the_training_tensors_and_applies_the_model_without_a_goal(unseen):
    """The predictor cycle's unconditioned prediction is VRED with the model's correction of the
    training tensors of the same window; with path_weight 0 it is untouched. With a goal, the
    solve alone decides up to the goal step, and the model corrects the base after it."""
    scene, view, samples = unseen
    models = weights_dir()
    held = DEFAULTS.replace(goal_release_s=0.0)            # the solved path to the end (no release)
    cycle = PredictorCycle(HumanBody.from_urdf(), models, held, scene)
    plain = PredictorCycle(HumanBody.from_urdf(), models, held)               # no scene: no path model
    assert cycle.path_model is not None and plain.path_model is None
    x = _tensors([samples], "train")
    k = 7                                                   # a window well into the session
    end = 2 * HISTORY + 4 * k                               # path_samples' k-th window (stride 4)
    q20 = view.session.q[::STEP]
    q_window = q20[end - HISTORY:end]
    gaze, eyes, on = view.gaze_window((end - 1) * STEP)
    assert on == 1.0
    with torch.no_grad():
        correction = run_path(cycle.path_model, {n: v[k:k + 1] for n, v in x.items()})[0].numpy()
    ref = reference(q_window[-1:])
    vred = plain.step(q_window, None).future
    expected = to_world(apply_path(to_local(vred[None], ref)[0], correction)[None], ref)[0]
    pred = cycle.step(q_window, None, gaze=gaze, gaze_eyes=eyes)
    assert pred.path and not plain.step(q_window, None).path
    np.testing.assert_allclose(pred.future, expected, atol=1e-5, rtol=0)
    assert np.abs(pred.future[-1, :2] - vred[-1, :2]).max() > 1e-3      # it did move the base
    # A goal: the solve alone decides (the path model is not applied).
    goal = view.links[(end - 1) * STEP, 9] + np.array([0.2, 0.1, 0.0])
    conditioned = cycle.step(q_window, goal, 30)
    plain.reset()
    assert not conditioned.path
    np.testing.assert_allclose(conditioned.future, plain.step(q_window, goal, 30).future, atol=1e-6, rtol=0)
    # A goal on step 12: the solve up to it, and after it the model's correction of the solved
    # prediction, growing from zero at the goal step; only the base moves.
    cycle.reset()
    plain.reset()
    early = cycle.step(q_window, goal, 12, gaze=gaze, gaze_eyes=eyes)
    solved = plain.step(q_window, goal, 12).future
    solved_local = to_local(solved[None], ref)[0]
    correction = predict_path(cycle.path_model, scene, to_local(q_window[None], ref)[0], solved_local, ref[0],
                              gaze, eyes)
    expected = to_world(apply_path(solved_local, correction, after=12)[None], ref)[0]
    assert early.path
    np.testing.assert_allclose(early.future, expected, atol=1e-5, rtol=0)
    np.testing.assert_array_equal(early.future[:12], solved[:12])
    assert np.abs(early.future[-1, :2] - solved[-1, :2]).max() > 1e-3
    others = [j for j in range(solved.shape[1]) if j not in PATH_BASE]
    np.testing.assert_array_equal(early.future[:, others], solved[:, others])
    cycle.configure(held.replace(path_after_goal=0.0))
    cycle.reset()
    assert not cycle.step(q_window, goal, 12, gaze=gaze, gaze_eyes=eyes).path
    cycle.configure(DEFAULTS.replace(path_weight=0.0))
    off = cycle.step(q_window, None, gaze=gaze, gaze_eyes=eyes)
    assert not off.path and np.array_equal(off.future, vred)


def test_goal_release_goes_over_to_the_unconditioned_prediction_after_the_goal_step(unseen):
    """``goal_release_s``: up to the goal step (plus ``goal_release_after_s``) the conditioned
    prediction is the solve's (with the path model after it), from ``release`` steps after that
    on the unconditioned prediction's, and linear in between, the heading by its wrapped
    difference; 0 leaves it as it was."""
    from affordance_predictor.online.cycle import release_goal

    solved = np.zeros((30, 66))
    free = np.ones((30, 66))
    solved[:, 5], free[:, 5] = np.pi - 0.1, -np.pi + 0.1              # headings 0.2 rad apart, across +-pi
    out = release_goal(solved, free, 10, 4)
    np.testing.assert_array_equal(out[:10], solved[:10])
    assert out[11, 0] == pytest.approx(0.5) and out[13:, 0] == pytest.approx(1.0)
    assert out[11, 5] == pytest.approx(np.pi) and out[13, 5] == pytest.approx(np.pi + 0.1)
    scene, view, _ = unseen
    cycle = PredictorCycle(HumanBody.from_urdf(), weights_dir(),
                           DEFAULTS.replace(goal_release_s=0.5, goal_release_after_s=0.0), scene)
    base = PredictorCycle(HumanBody.from_urdf(), weights_dir(), DEFAULTS.replace(goal_release_s=0.0), scene)
    end = 2 * HISTORY + 28
    q_window = view.session.q[::STEP][end - HISTORY:end]
    gaze, eyes, _ = view.gaze_window((end - 1) * STEP)
    goal = view.links[(end - 1) * STEP, 9] + np.array([0.2, 0.1, 0.0])
    released = cycle.step(q_window, goal, 12, gaze=gaze, gaze_eyes=eyes).future
    held = base.step(q_window, goal, 12, gaze=gaze, gaze_eyes=eyes).future
    free = base.step(q_window, None, gaze=gaze, gaze_eyes=eyes).future
    np.testing.assert_allclose(released[:12], held[:12], atol=1e-6, rtol=0)
    np.testing.assert_allclose(released[22:], free[22:], atol=1e-5, rtol=0)
    share = 0.5                                                        # step 17: half way over
    np.testing.assert_allclose(released[16, :3], held[16, :3] + share * (free[16, :3] - held[16, :3]), atol=1e-5)
    assert np.abs(released[-1, :2] - held[-1, :2]).max() > 1e-3
    cycle.configure(DEFAULTS.replace(goal_release_s=0.5, goal_release_after_s=0.25))   # 5 steps later
    cycle.reset()
    later = cycle.step(q_window, goal, 12, gaze=gaze, gaze_eyes=eyes).future
    np.testing.assert_allclose(later[:17], held[:17], atol=1e-6, rtol=0)
    np.testing.assert_allclose(later[27:], free[27:], atol=1e-5, rtol=0)
    cycle.configure(DEFAULTS.replace(goal_release_s=0.0))
    cycle.reset()
    np.testing.assert_allclose(cycle.step(q_window, goal, 12, gaze=gaze, gaze_eyes=eyes).future, held,
                               atol=1e-6, rtol=0)


def test_the_shipped_model_corrects_the_base_of_an_unseen_person(unseen):
    """1.5 s ahead, the base (x, y) and the heading are much closer to the truth than VRED's."""
    _, _, samples = unseen
    x = _tensors([samples], "train")
    errors = path_errors(load_model(weights_dir() / "motion_path.pt", "motion_path"), x)
    assert errors["corrected base m"] < 0.75 * errors["VRED base m"], errors
    assert errors["corrected heading rad"] < 0.85 * errors["VRED heading rad"], errors
    # Without gaze it still helps (the room and the history alone).
    blind = path_errors(load_model(weights_dir() / "motion_path.pt", "motion_path"), without_gaze(x))
    assert blind["corrected base m"] < 0.9 * blind["VRED base m"], blind


def test_a_window_without_gaze_gets_the_path_model_trained_without_it(unseen, tmp_path):
    """Where the models folder has ``motion_path_plain.pt`` (here an untrained one), a window
    without gaze gets its correction; a window with gaze gets ``motion_path.pt``'s, as it does
    from a folder without the plain file, which serves windows without gaze too."""
    from dataclasses import asdict

    from affordance_predictor.models.checkpoint import save_checkpoint
    from affordance_predictor.motion.path_model import PLAIN_FILE, PathConfig, PathNet

    scene, view, samples = unseen
    with_plain, without = tmp_path / "with", tmp_path / "without"
    for folder in (with_plain, without):
        folder.mkdir()
        for f in weights_dir().glob("*.pt"):
            if f.name != PLAIN_FILE:
                (folder / f.name).symlink_to(f)
    torch.manual_seed(3)
    blind = PathNet(PathConfig(gaze_dropout=1.0))
    save_checkpoint(with_plain / PLAIN_FILE, "motion_path", asdict(blind.config), blind.state_dict())
    cycle = PredictorCycle(HumanBody.from_urdf(), with_plain, DEFAULTS, scene)
    shipped = PredictorCycle(HumanBody.from_urdf(), without, DEFAULTS, scene)
    assert cycle.path_model_plain is not None and shipped.path_model_plain is None
    x = _tensors([samples], "train")
    k = 5
    end = 2 * HISTORY + 4 * k
    q_window = view.session.q[::STEP][end - HISTORY:end]
    gaze, eyes, _ = view.gaze_window((end - 1) * STEP)
    ref = reference(q_window[-1:])
    vred = to_local(PredictorCycle(HumanBody.from_urdf(), weights_dir(), DEFAULTS).step(q_window, None).future[None],
                    ref)[0]
    one = {n: v[k:k + 1] for n, v in x.items()}
    with torch.no_grad():
        blind_correction = run_path(cycle.path_model_plain.eval(), without_gaze(one))[0].numpy()
        gaze_correction = run_path(cycle.path_model.eval(), one)[0].numpy()
    no_gaze = cycle.step(q_window, None)
    assert no_gaze.path and no_gaze.path_plain
    np.testing.assert_allclose(no_gaze.future, to_world(apply_path(vred, blind_correction)[None], ref)[0],
                               atol=1e-5, rtol=0)
    one_model = shipped.step(q_window, None)
    assert one_model.path and not one_model.path_plain
    assert not np.allclose(no_gaze.future, one_model.future, atol=1e-4)
    with_gaze = cycle.step(q_window, None, gaze=gaze, gaze_eyes=eyes)
    assert with_gaze.path and not with_gaze.path_plain
    np.testing.assert_allclose(with_gaze.future, to_world(apply_path(vred, gaze_correction)[None], ref)[0],
                               atol=1e-5, rtol=0)
    np.testing.assert_array_equal(with_gaze.future, shipped.step(q_window, None, gaze=gaze, gaze_eyes=eyes).future)


def test_the_shipped_plain_path_model_corrects_the_base_without_gaze(unseen):
    """The shipped path model trained without gaze, on an unseen person's windows with the gaze
    left out: much closer to the true base 1.5 s ahead than VRED."""
    from affordance_predictor.motion.path_model import PLAIN_FILE

    _, _, samples = unseen
    x = without_gaze(_tensors([samples], "train"))
    errors = path_errors(load_model(weights_dir() / PLAIN_FILE, "motion_path"), x)
    assert errors["corrected base m"] < 0.8 * errors["VRED base m"], errors
    assert errors["corrected heading rad"] < 0.9 * errors["VRED heading rad"], errors


def test_path_models_averaged_into_one_checkpoint(unseen, tmp_path, capsys):
    """`train path --average` writes one path model whose correction is the mean of its members'
    (an average given counts as its members), which load_model rebuilds and the predictor cycle
    loads as any path model; one path model alone is refused, and so is a flag that trains."""
    from dataclasses import asdict

    from affordance_predictor.cli.main import main
    from affordance_predictor.models import save_checkpoint
    from affordance_predictor.motion.path_model import PathConfig, PathEnsemble, PathNet

    scene, _, samples = unseen
    x = _tensors([samples], "train")
    torch.manual_seed(0)
    nets = [PathNet(PathConfig()).eval(), PathNet(PathConfig(hidden=32)).eval()]
    paths = [tmp_path / "motion_path.pt", tmp_path / "small.pt"]
    for net, path in zip(nets, paths):
        save_checkpoint(path, "motion_path", asdict(net.config), net.state_dict())
    assert main(["train", "path", "--average", *map(str, paths), "--out", str(tmp_path / "mean")]) == 0
    mean = load_model(tmp_path / "mean" / "motion_path.pt", "motion_path")
    assert isinstance(mean, PathEnsemble) and mean.config.hidden == 256 and not mean.training
    with torch.no_grad():
        want = torch.stack([run_path(n, x) for n in nets])
        got = run_path(mean, x)
    assert not torch.allclose(want[0], want[1], atol=1e-3)
    assert torch.allclose(got, want.mean(0), atol=1e-6)
    # The mean of two and a third model make a mean of three.
    third = PathNet(PathConfig(hidden=16)).eval()
    save_checkpoint(tmp_path / "third.pt", "motion_path", asdict(third.config), third.state_dict())
    assert main(["train", "path", "--average", str(tmp_path / "mean" / "motion_path.pt"), str(tmp_path / "third.pt"),
                 "--out", str(tmp_path / "three.pt")]) == 0
    three = load_model(tmp_path / "three.pt", "motion_path")
    with torch.no_grad():
        assert torch.allclose(run_path(three, x), torch.cat([want, run_path(third, x)[None]]).mean(0), atol=1e-6)
    # The predictor cycle takes it from a models folder like the model it replaces.
    folder = tmp_path / "models"
    folder.mkdir()
    for f in weights_dir().glob("*.pt"):
        (folder / f.name).symlink_to(f)
    (folder / "motion_path.pt").unlink()
    (folder / "motion_path.pt").symlink_to(tmp_path / "mean" / "motion_path.pt")
    cycle = PredictorCycle(HumanBody.from_urdf(), folder, DEFAULTS, scene)
    assert isinstance(cycle.path_model, PathEnsemble)
    capsys.readouterr()
    assert main(["train", "path", "--average", str(paths[0]), "--out", str(tmp_path / "one.pt")]) != 0
    assert "average at least two path models, not 1" in capsys.readouterr().err
    assert main(["train", "path", "--average", *map(str, paths), "--epochs", "3", "--out", str(tmp_path / "bad")]) != 0
    assert "--average trains nothing, so --epochs would do nothing" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists() and not (tmp_path / "one.pt").exists()


def test_path_members_of_one_size_run_in_one_batched_pass(unseen):
    """Members of one size are called in one stacked pass out of training: the same correction
    as each member called and averaged, with rooms of any number of surfaces masked alike, and
    weights loaded afterwards take effect (the stacked copy follows them)."""
    from affordance_predictor.motion.path_model import PathConfig, PathEnsemble, PathNet

    _, _, samples = unseen
    x = _tensors([samples], "train")
    x["mask"][::3, -1] = False                      # windows with one surface fewer
    torch.manual_seed(1)
    mean = PathEnsemble([PathConfig(), PathConfig(), PathConfig()]).eval()
    with torch.no_grad():
        want = torch.stack([run_path(m, x) for m in mean.members]).mean(0)
        got = run_path(mean, x)
        assert mean._stack is not None              # the batched pass ran
        assert torch.allclose(got, want, atol=1e-5)
        other = PathNet(PathConfig())
        mean.members[1].load_state_dict(other.state_dict())
        want = torch.stack([run_path(m, x) for m in mean.members]).mean(0)
        assert not torch.allclose(got, want, atol=1e-4)
        assert torch.allclose(run_path(mean, x), want, atol=1e-5)
    # With gradients on (or while training) each member runs as itself: the answer carries the
    # members' gradients, which the stacked (detached) copy would not.
    trained = run_path(mean, x)
    assert trained.requires_grad and torch.allclose(trained.detach(), want, atol=1e-5)
    # Members of other sizes cannot stack and run one by one.
    mixed = PathEnsemble([PathConfig(), PathConfig(hidden=32)]).eval()
    with torch.no_grad():
        assert torch.allclose(run_path(mixed, x), torch.stack([run_path(m, x) for m in mixed.members]).mean(0))
    assert mixed._stack is None


def test_the_windows_read_from_a_folder_are_kept_there_for_the_next_path_model(tmp_path, monkeypatch):
    """``load_path_samples`` with the VRED's digest writes the windows into the folder's cache
    and reads them back from it, to the bit, without touching the sessions; another VRED, or a
    session written again, is another key (the sessions are read again)."""
    import os

    import affordance_predictor.motion.path as path_module
    from affordance_predictor.data.cache import CACHE_FOLDER
    from affordance_predictor.motion.path import file_digest, load_path_samples, samples_cache

    scene = load_scene()
    write_session(tmp_path, simulate_session(scene, sample_people(1, 29)[0], 1.0, seed=29))
    vred_file = weights_dir() / "motion_vred.pt"
    vred = load_model(vred_file, "motion_vred")
    digest = file_digest(vred_file)
    read = load_path_samples(tmp_path, [1], vred, digest)
    cache = samples_cache(tmp_path, [1], digest)
    assert cache.is_file() and cache.parent.name == CACHE_FOLDER
    assert len(read) == 1 and len(read[0]["ref"]) > 10

    def no_sessions(*_args, **_kw):
        raise AssertionError("the sessions were read although the cache has the windows")

    monkeypatch.setattr(path_module, "training_views", no_sessions)
    again = load_path_samples(tmp_path, [1], vred, digest)
    assert len(again) == 1 and again[0].keys() == read[0].keys()
    for key, value in read[0].items():
        assert again[0][key].dtype == value.dtype and np.array_equal(again[0][key], value), key
    # Another VRED (its labels differ), other people, or a session file written again: other keys.
    assert samples_cache(tmp_path, [1], "0" * 40) != cache
    assert samples_cache(tmp_path, [1, 2], digest) != cache
    human = next(tmp_path.glob("p1_1_human_data.hdf5"))
    st = human.stat()
    os.utime(human, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert samples_cache(tmp_path, [1], digest) != cache
    with pytest.raises(AssertionError, match="sessions were read"):
        load_path_samples(tmp_path, [1], vred, digest)
    # Without a digest nothing is cached: the sessions are read.
    with pytest.raises(AssertionError, match="sessions were read"):
        load_path_samples(tmp_path, [1], vred)
    # A cache file that cannot be read is read around (with a warning) and written again.
    monkeypatch.undo()
    fresh = samples_cache(tmp_path, [1], digest)
    fresh.write_bytes(b"not an npz file")
    mended = load_path_samples(tmp_path, [1], vred, digest)
    np.testing.assert_array_equal(mended[0]["truth"], read[0]["truth"])
    with np.load(fresh) as z:
        assert int(z["sessions"]) == 1


def test_a_cache_file_that_cannot_be_read_or_written_is_read_around(tmp_path, caplog):
    """``data.cache``: a missing, broken or cut-off cache file reads as none (with a warning
    where it exists), and a cache that cannot be written says so and keeps nothing."""
    from affordance_predictor.data.cache import read_cache, write_cache

    arrays = {"a": np.arange(5.0), "b": np.ones((2, 3), np.int64)}
    good = tmp_path / "cache" / "x_1.npz"
    assert read_cache(good) is None
    assert write_cache(good, arrays)
    back = read_cache(good)
    assert back.keys() == arrays.keys() and all(np.array_equal(back[k], arrays[k]) for k in arrays)
    cut = tmp_path / "cache" / "x_2.npz"
    cut.write_bytes(good.read_bytes()[:40])
    junk = tmp_path / "cache" / "x_3.npz"
    junk.write_bytes(b"not an npz file")
    with caplog.at_level("WARNING"):
        assert read_cache(cut) is None and read_cache(junk) is None
    assert caplog.text.count("unreadable") == 2
    blocked = tmp_path / "a_file"
    blocked.write_text("")
    with caplog.at_level("WARNING"):
        assert not write_cache(blocked / "cache" / "x.npz", arrays)
    assert "cannot keep" in caplog.text

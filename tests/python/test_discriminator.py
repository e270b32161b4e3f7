from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest
import torch

import advplan
from advplan import discriminator as D
from advplan import planar
from advplan.adversarial import LOOP_NEIGHBOURS


def reference_encoding(points: np.ndarray, samples: int) -> np.ndarray:
    """A plain numpy r: directions per state, resampled in their own arc length, re-normalised."""
    seg = points[:, 1:] - points[:, :-1]
    norms = np.linalg.norm(seg, axis=2, keepdims=True)
    u = np.where(norms > 1e-12, seg / np.where(norms > 1e-12, norms, 1), 0.0)
    steps = np.linalg.norm(np.diff(u, axis=0), axis=2).sum(axis=1)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    if arc[-1] == 0:
        out = np.repeat(u[:1], samples, axis=0)
    else:
        targets = np.linspace(0, arc[-1], samples)
        out = np.stack([np.stack([np.interp(targets, arc, u[:, k, c]) for c in range(3)], axis=1)
                        for k in range(u.shape[1])], axis=1)
    n = np.linalg.norm(out, axis=2, keepdims=True)
    return np.where(n > 1e-12, out / np.where(n > 1e-12, n, 1), 0.0).reshape(samples, -1)


@pytest.fixture(scope="module")
def encoder(arm) -> advplan.MotionEncoder:
    return advplan.MotionEncoder(arm, ["shoulder", "elbow", "hand"], 30)


def test_encoder_matches_numpy_reference(encoder) -> None:
    rng = np.random.default_rng(0)
    for n in (2, 3, 17, 80):
        points = rng.normal(size=(n, 3, 3))
        np.testing.assert_allclose(encoder.encode_key_points(points), reference_encoding(points, 30), atol=1e-12)


def test_segment_lengths_do_not_change_r(arm, encoder) -> None:
    path = np.random.default_rng(1).uniform(arm.lower_limits, arm.upper_limits, (12, 7))
    points = encoder.key_points(path)
    longer = points.copy()
    longer[:, 2] = points[:, 1] + 1.7 * (points[:, 2] - points[:, 1])  # a forearm 1.7 times as long
    longer += np.array([0.3, -0.2, 0.1])  # and the whole arm elsewhere
    assert np.abs(longer - points).max() > 0.1
    np.testing.assert_allclose(encoder.encode_key_points(longer), encoder.encode_key_points(points), atol=1e-12)
    bent = points.copy()
    bent[:, 2] = points[:, 1] + (points[:, 2] - points[:, 1]) @ np.diag([1.0, 1.7, 1.0])  # directions change
    assert np.abs(encoder.encode_key_points(bent) - encoder.encode_key_points(points)).max() > 0.01
    np.testing.assert_allclose(encoder.encode(path), encoder.encode_key_points(points), atol=1e-12)


def test_simple_motions_give_known_encodings() -> None:
    enc = advplan.MotionEncoder.for_key_points(3, 5)
    still = np.array([[[0, 0, 0], [1, 0, 0], [2, 0, 0]]] * 4, dtype=float)
    np.testing.assert_allclose(enc.encode_key_points(still), np.tile([1, 0, 0, 1, 0, 0], (5, 1)))
    turn = np.array([[[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 0, 0], [0, 1, 0], [0, 2, 0]]], dtype=float)
    t = np.linspace(0, 1, 5)[:, None]
    expected = (1 - t) * [1, 0, 0] + t * [0, 1, 0]
    expected /= np.linalg.norm(expected, axis=1, keepdims=True)
    np.testing.assert_allclose(enc.encode_key_points(turn), np.hstack([expected, expected]), atol=1e-12)
    coincident = still.copy()
    coincident[:, 2] = coincident[:, 1]  # hand on the elbow: no direction
    np.testing.assert_allclose(enc.encode_key_points(coincident)[:, 3:], 0.0)
    with pytest.raises(ValueError, match="at least 2 states"):
        enc.encode_key_points(still[:1])
    with pytest.raises(ValueError, match="NaN"):
        enc.encode_key_points(np.full((3, 3, 3), np.nan))
    with pytest.raises(ValueError, match=r"points: expected shape \(n, 3, 3\), got \(4, 2, 3\)"):
        enc.encode_key_points(still[:, :2])


def test_prefix_encodings_equal_encodings_of_prefixes(arm, encoder) -> None:
    path = np.random.default_rng(2).uniform(arm.lower_limits, arm.upper_limits, (9, 7))
    prefixes = encoder.encode_prefixes(path)
    assert prefixes.shape == (8, 30, 6)
    for j in range(2, 10):
        np.testing.assert_allclose(prefixes[j - 2], encoder.encode(path[:j]), atol=1e-12)
    stacked = D.prefix_encodings(encoder, [path, path[:4]])
    assert stacked.shape == (8 + 3, 30, 6)


def separable_data(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """'Real' encodings point up, 'fake' ones down, with noise."""
    rng = np.random.default_rng(seed)
    real = rng.normal(0, 0.5, (n, 30, 6)) + [0, 0, 1, 0, 0, 1]
    fake = rng.normal(0, 0.5, (n // 2, 30, 6)) - [0, 0, 1, 0, 0, 1]
    return real, fake


def test_training_is_seeded_and_learns(tmp_path: Path) -> None:
    real, fake = separable_data(600, 0)
    settings = D.TrainingSettings(epochs=3, seed=5, progress=False)
    model, history = D.train_discriminator(real, fake, settings)
    assert [h["epoch"] for h in history] == [1, 2, 3]
    assert history[-1]["val_accuracy"] > 0.95 and history[-1]["val_auc"] > 0.99
    again, _ = D.train_discriminator(real, fake, settings)
    for a, b in zip(model.state_dict().values(), again.state_dict().values()):
        assert torch.equal(a, b)
    assert D.roc_auc(np.array([0.1, 0.4, 0.35, 0.8]), np.array([0, 0, 1, 1])) == 0.75
    with pytest.raises(ValueError, match=r"real: expected shape \(N, 30, 6\), got \(4, 30, 5\)"):
        D.train_discriminator(np.zeros((4, 30, 5)), fake, settings)


def test_cpp_inference_matches_pytorch(tmp_path: Path, arm, encoder) -> None:
    real, fake = separable_data(200, 1)
    model, _ = D.train_discriminator(real, fake, D.TrainingSettings(epochs=1, seed=1, progress=False))
    path = D.export_discriminator(model, tmp_path / "d.safetensors", key_links=encoder.key_links)
    network = advplan.DiscriminatorNetwork.load(str(path))
    assert network.multiply_adds == D.Architecture().multiply_adds() == 43968
    # PyTorch's logits on random inputs and on real encodings of arm motions are the reference (the
    # C++ forward pass is also checked against a hand-computed one: tests/cpp/test_nn.cpp).
    motions = np.random.default_rng(3).uniform(arm.lower_limits, arm.upper_limits, (6, 7))
    inputs = np.concatenate([np.random.default_rng(4).normal(size=(64, 30, 6)), encoder.encode_prefixes(motions)])
    inputs = inputs.astype(np.float32)
    with torch.no_grad():
        expected = model(torch.from_numpy(inputs)).numpy()
    assert expected.std() > 0.01  # a network that says one thing to every input would pass below
    for batch in (1, 16, len(inputs)):
        np.testing.assert_allclose(network.forward(inputs[:batch]), expected[:batch], atol=1e-5, rtol=0)
    reloaded, metadata = D.load_discriminator(path)
    assert metadata["resampling"] == "direction_arc_length" and json.loads(metadata["key_links"]) == encoder.key_links
    with torch.no_grad():
        np.testing.assert_array_equal(reloaded(torch.from_numpy(inputs)).numpy(), expected)
    # The planner's cost is φ(D(r(path))) on the same network.
    cost = advplan.DiscriminatorCost(encoder, network)
    p = model.probability(encoder.encode(motions)[None])[0]
    assert cost.evaluate_path(motions) == pytest.approx(-np.log(p), rel=1e-4)
    one_minus = advplan.DiscriminatorCost(encoder, network, phi="one_minus")
    assert one_minus.evaluate_path(motions) == pytest.approx(1 - p, abs=1e-5)
    assert cost.evaluate_path(motions[:1]) == 0.0


def test_a_goal_conditioned_network_sees_the_goal_and_refuses_an_encoder_without_it(tmp_path: Path, arm) -> None:
    """D trained with the goal appended (LoopSettings.goal_conditioned) takes width 9 and key links
    ending in 'goal'; the planner's cost with a query's goal_encoder is φ(D) of the motion encoded
    toward that goal; the encoder without the goal is refused, naming the difference."""
    encoder = advplan.MotionEncoder(arm, edge_step=0.15)
    path = np.array([[0, 0, 0, 0, 0, 0, 0], [0.4, 0.6, -0.2, 0.9, 0, 0, 0], [0.8, 1.2, 0.1, 1.2, 0, 0, 0.0]])
    towards = D.goal_encoder(encoder, path[-1])
    np.testing.assert_array_equal(towards.goal, arm.link_positions(path[-1], ["hand"])[0])
    assert towards.width == 9 and towards.key_links == ["shoulder", "elbow", "hand", "goal"]
    np.testing.assert_array_equal(D.encode_motion(encoder, path, goal=True), towards.encode(path))
    x = D.prefix_encodings(encoder, [path, path[::-1]], every_state=True, goal=True)
    assert x.shape[1:] == (30, 9)
    # The hand's direction to the goal, at the last sample of the whole motion: zero (it is there).
    np.testing.assert_allclose(towards.encode(path)[-1, 6:], 0.0, atol=1e-12)
    torch.manual_seed(0)
    model = D.Discriminator(D.Architecture(width=9))
    weights = D.export_discriminator(model, tmp_path / "goal.safetensors", key_links=towards.key_links, edge_step=0.15)
    network = advplan.DiscriminatorNetwork.load(str(weights))
    cost = advplan.DiscriminatorCost(towards, network)
    p = model.probability(towards.encode(path)[None])[0]
    assert cost.evaluate_path(path) == pytest.approx(-np.log(p), rel=1e-4)
    with pytest.raises(ValueError, match=r"the network takes 30 × 9 inputs, the encoder makes 30 × 6"):
        advplan.DiscriminatorCost(encoder, network)
    with pytest.raises(ValueError, match="goal needs joint-space paths"):
        D.prefix_encodings(encoder, [np.zeros((3, 3, 3))], key_points=True, goal=True)
    with pytest.raises(ValueError, match="has a goal already"):
        towards.with_goal(np.zeros(3))


def write_safetensors(path: Path, header: dict, data: bytes) -> None:
    raw = json.dumps(header).encode()
    path.write_bytes(struct.pack("<Q", len(raw)) + raw + data)


def test_bad_weight_files_give_clear_errors(tmp_path: Path, encoder) -> None:
    model = D.Discriminator()
    good = D.export_discriminator(model, tmp_path / "good.safetensors", key_links=encoder.key_links)
    raw = good.read_bytes()
    (tmp_path / "truncated.safetensors").write_bytes(raw[: len(raw) - 100])
    with pytest.raises(advplan.Error, match=r"truncated\.safetensors': tensor '.*' is truncated"):
        advplan.DiscriminatorNetwork.load(str(tmp_path / "truncated.safetensors"))
    (tmp_path / "short.safetensors").write_bytes(raw[:4])
    with pytest.raises(advplan.Error, match="is truncated: 4 bytes"):
        advplan.DiscriminatorNetwork.load(str(tmp_path / "short.safetensors"))
    (tmp_path / "garbage.safetensors").write_bytes(struct.pack("<Q", 20) + b"not json at all....." + b"\0" * 8)
    with pytest.raises(advplan.Error, match="not valid JSON"):
        advplan.DiscriminatorNetwork.load(str(tmp_path / "garbage.safetensors"))
    with pytest.raises(advplan.FileNotFound, match="nothing.safetensors"):
        advplan.DiscriminatorNetwork.load(str(tmp_path / "nothing.safetensors"))

    header_size = struct.unpack("<Q", raw[:8])[0]
    header = json.loads(raw[8:8 + header_size])
    data = raw[8 + header_size:]
    def tampered(name: str, edit) -> Path:
        changed = json.loads(json.dumps(header))
        edit(changed)
        write_safetensors(tmp_path / name, changed, data)
        return tmp_path / name

    cases = [
        ("shape.safetensors", lambda h: h["conv2.weight"].update(shape=[16, 8, 10]),
         r"tensor 'conv2.weight' has shape \[16, 8, 10\], expected \[16, 16, 5\]"),
        ("dtype.safetensors", lambda h: h["fc.bias"].update(dtype="F16"), "tensor 'fc.bias' has dtype F16, expected F32"),
        ("missing.safetensors", lambda h: h["__metadata__"].update(channels="[16, 16, 16, 16]", strides="[1, 2, 2, 2]"),
         "tensor 'conv4.weight' is missing"),
        ("unowned.safetensors", lambda h: h.pop("conv3.bias"), r"bytes \d+–\d+ of the data section belong to no tensor"),
        ("foreign.safetensors", lambda h: h["__metadata__"].update(format="something else"), "not an advplan discriminator"),
    ]
    for name, edit, pattern in cases:
        with pytest.raises(advplan.Error, match=pattern):
            advplan.DiscriminatorNetwork.load(str(tampered(name, edit)))
    with pytest.raises(ValueError, match="not an advplan discriminator"):
        D.load_discriminator(tmp_path / "foreign.safetensors")

    # A network made for another encoder is refused by the cost, saying what differs.
    other = D.export_discriminator(D.Discriminator(D.Architecture(samples=20)), tmp_path / "k20.safetensors",
                                   key_links=encoder.key_links)
    with pytest.raises(ValueError, match=r"network takes 20 × 6 inputs, the encoder makes 30 × 6"):
        advplan.DiscriminatorCost(encoder, advplan.DiscriminatorNetwork.load(str(other)))
    old_rule = D.export_discriminator(model, tmp_path / "rule.safetensors", key_links=encoder.key_links,
                                      resampling="arc_length")
    with pytest.raises(ValueError, match="resampling 'arc_length'"):
        advplan.DiscriminatorCost(encoder, advplan.DiscriminatorNetwork.load(str(old_rule)))
    with pytest.raises(ValueError, match="phi must be"):
        advplan.DiscriminatorCost(encoder, advplan.DiscriminatorNetwork.load(str(good)), phi="log")


def test_a_network_carries_to_another_arm_by_role_and_only_deliberately(tmp_path: Path, encoder, panda) -> None:
    """A network trained on the human arm's shoulder, elbow and hand, with their roles recorded,
    is refused on the Panda's links by name, and accepted where the caller says which roles the
    Panda's links play (the same roles, in the same order); it then scores and plans on the Panda."""
    roles = ["shoulder", "elbow", "wrist"]
    model = D.Discriminator()
    human = advplan.DiscriminatorNetwork.load(str(D.export_discriminator(
        model, tmp_path / "human.safetensors", key_links=encoder.key_links, roles=roles)))
    on_panda = advplan.MotionEncoder(panda, ["panda_link2", "panda_link4", "panda_link7"], encoder.samples)
    with pytest.raises(ValueError, match=r'trained on key links \["shoulder","elbow","hand"\] as roles '
                                         r'\["shoulder","elbow","wrist"\], the encoder uses \["panda_link2".*roles=\)'):
        advplan.DiscriminatorCost(on_panda, human)
    with pytest.raises(ValueError, match=r'the encoder.s key links \["panda_link2","panda_link4","panda_link7"\] are '
                                         r'given as roles \["elbow","shoulder","wrist"\]'):
        advplan.DiscriminatorCost(on_panda, human, roles=["elbow", "shoulder", "wrist"])
    with pytest.raises(ValueError, match=r'2 roles \["shoulder","elbow"\] for the encoder.s 3 key links'):
        advplan.DiscriminatorCost(on_panda, human, roles=roles[:2])
    cost = advplan.DiscriminatorCost(on_panda, human, roles=roles)
    assert cost.roles == roles and advplan.DiscriminatorCost(encoder, human).roles == []
    # A network that records no roles can be used only with its own links.
    nameless = advplan.DiscriminatorNetwork.load(str(D.export_discriminator(
        model, tmp_path / "nameless.safetensors", key_links=encoder.key_links)))
    with pytest.raises(ValueError, match="records no roles .'key_roles'.: it can be used only with those links"):
        advplan.DiscriminatorCost(on_panda, nameless, roles=roles)
    with pytest.raises(ValueError, match=r"roles must name each of the 3 key links"):
        D.export_discriminator(model, tmp_path / "bad.safetensors", key_links=encoder.key_links, roles=["shoulder"])
    # Carried over, it plans the Panda with the network in its cost.
    world = advplan.CollisionWorld(panda)
    start, goal = np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8]), np.array([0.8, -0.3, 0.2, -1.8, 0.1, 1.7, 0.8])
    both = advplan.WeightedSumCost([(1.0, advplan.JointPathLength(7)), (1.0, cost)])
    result = advplan.RrtStar(advplan.RrtStarSettings(max_iterations=300, seed=1)).solve(
        advplan.PlanningProblem(world, start, goal, cost=both))
    assert result.status == advplan.PlanStatus.exact and np.isfinite(result.cost)


def test_planner_learns_to_bulge_like_the_demonstrations(tmp_path: Path) -> None:
    """Demonstrations bend the elbow on the way; the naive planner keeps it straight. With a small
    trained D in the cost, the plans bend it too."""
    robot = planar.two_link_arm()
    world = advplan.CollisionWorld(robot)
    encoder = advplan.MotionEncoder(robot, ["base", "elbow", "hand"], 30)
    start, goal = np.array([0.0, 0.5]), np.array([1.5, 0.5])
    rng = np.random.default_rng(0)
    t = np.linspace(0, 1, 20)[:, None]
    demos = [np.hstack([1.5 * t, 0.5 + h * np.sin(np.pi * t)]) for h in rng.uniform(0.8, 1.2, 40)]
    problem = advplan.PlanningProblem(world, start, goal)
    naive_settings = advplan.RrtStarSettings(max_iterations=400, range=0.3, resolution=0.02)
    naive = advplan.plan_many([problem] * 30, naive_settings, threads=2)
    bend = lambda path: np.interp(np.linspace(0, 1, 50), np.linspace(0, 1, len(path)), path[:, 1]).max()
    naive_bend = np.median([bend(r.path) for r in naive])
    assert naive_bend < 0.7

    model, history = D.train_discriminator(D.prefix_encodings(encoder, demos),
                                           D.prefix_encodings(encoder, [r.path for r in naive]),
                                           D.TrainingSettings(epochs=10, seed=0, progress=False))
    assert history[-1]["val_accuracy"] > 0.8  # the shortest prefixes of both classes look alike
    network = advplan.DiscriminatorNetwork.load(str(D.export_discriminator(model, tmp_path / "d.safetensors",
                                                                        key_links=encoder.key_links)))
    # A briefly trained D is unsure (its loss stays near 0.5), so its term gets a weight of 5.
    cost = advplan.WeightedSumCost([(1.0, advplan.JointPathLength(2)),
                                    (5.0, advplan.DiscriminatorCost(encoder, network))])
    learned_problem = advplan.PlanningProblem(world, start, goal, cost=cost)
    learned = advplan.plan_many([learned_problem] * 6, advplan.RrtStarSettings(max_iterations=2000, range=0.3,
                                                                               resolution=0.02), threads=2)
    for r in learned:
        assert r.status == advplan.PlanStatus.exact
        assert r.cost == pytest.approx(cost.evaluate_path(r.path), rel=1e-6)
    learned_bend = np.median([bend(r.path) for r in learned])
    assert learned_bend > naive_bend + 0.4, f"learned {learned_bend:.2f} vs naive {naive_bend:.2f}"


def test_edges_are_drawn_at_the_step(arm) -> None:
    encoder = advplan.MotionEncoder(arm, edge_step=0.1)
    path = np.array([[0.0] * 7, [0.5, 0, 0, 0, 0, 0, 0], [0.5, 0.05, 0, 0, 0, 0, 0]])
    drawn = encoder.drawn(path)
    assert len(drawn) == 1 + 5 + 1  # 0.5 rad in 5 pieces, 0.05 rad in one
    np.testing.assert_array_equal(drawn[[0, 5, 6]], path)
    np.testing.assert_allclose(np.diff(drawn[:6, 0]), 0.1)
    # r sees the arc the arm sweeps, not the chord between the states
    assert not np.allclose(encoder.encode(path), advplan.MotionEncoder(arm).encode(path))
    np.testing.assert_allclose(encoder.encode(path), advplan.MotionEncoder(arm).encode(drawn), atol=1e-12)
    nodes = encoder.encode_prefixes(path)
    assert nodes.shape == (2, 30, 6)
    np.testing.assert_allclose(nodes[0], encoder.encode(path[:2]), atol=1e-12)
    assert encoder.encode_prefixes(path, every_state=True).shape == (6, 30, 6)
    x, groups = D.prefix_encodings(encoder, [path, path[:2]], every_state=True, groups=True)
    assert len(x) == 6 + 5 and list(groups) == [0] * 6 + [1] * 5
    with pytest.raises(ValueError, match="edge_step must be finite and ≥ 0"):
        advplan.MotionEncoder(arm, edge_step=-0.1)


def test_planner_cost_draws_edges_like_the_encoder(tmp_path: Path, arm) -> None:
    """The planner's prefixes are drawn as the training data were: the cost a plan reports equals
    φ(D(r(path))) computed from the encoder, and a network trained on other drawing is refused."""
    encoder = advplan.MotionEncoder(arm, edge_step=0.05)
    torch.manual_seed(0)
    model = D.Discriminator()
    weights = D.export_discriminator(model, tmp_path / "d.safetensors", key_links=encoder.key_links, edge_step=0.05)
    network = advplan.DiscriminatorNetwork.load(str(weights))
    term = advplan.DiscriminatorCost(encoder, network)
    world = advplan.CollisionWorld(arm)
    problem = advplan.PlanningProblem(world, np.zeros(7), np.array([0.6, 0.8, 0.2, 0.9, 0, 0, 0]),
                                      cost=advplan.WeightedSumCost([(1.0, advplan.JointPathLength(7)), (1.0, term)]))
    # The planner checks its tree as it goes: every up-to-date node's cost equals a fresh evaluation
    # of its prefix (edges drawn, memo and all), under the wide rewiring the experiments use.
    settings = advplan.RrtStarSettings(max_iterations=500, range=0.5, resolution=0.05, seed=3, **LOOP_NEIGHBOURS,
                                       check_tree_every=50)
    result = advplan.RrtStar(settings).solve(problem)
    assert result.status == advplan.PlanStatus.exact and result.stats.rewires > 0
    length = np.linalg.norm(np.diff(result.path, axis=0), axis=1).sum()
    with torch.no_grad():
        logit = float(model(torch.as_tensor(encoder.encode(result.path)[None], dtype=torch.float32)))
    assert result.cost == pytest.approx(length + float(torch.nn.functional.softplus(torch.tensor(-logit))), abs=1e-5)
    with pytest.raises(ValueError, match="drawn at edge_step 0 rad, the encoder draws at 0.05 rad"):
        advplan.DiscriminatorCost(encoder, advplan.DiscriminatorNetwork.load(
            str(D.export_discriminator(model, tmp_path / "old.safetensors", key_links=encoder.key_links))))


@pytest.mark.parametrize("neighbours", ["defaults", "loop"])
def test_bounded_prefixes_plan_what_scoring_every_prefix_plans(tmp_path: Path, arm, neighbours: str) -> None:
    """With cost = length + φ(D) the planner scores only the neighbours whose length bound could
    still win; the plan must be the one scoring every neighbour gives, to the bit. The reference
    turns the bound off with a zero-weight term that has no sign (adding 0 changes no score).
    The cost's D scores batches of one differently in the last bits, so this also checks that
    bounding never scores a prefix alone where the full scoring batched it."""
    encoder = advplan.MotionEncoder(arm, edge_step=0.05)
    torch.manual_seed(2)
    network = advplan.DiscriminatorNetwork.load(str(D.export_discriminator(
        D.Discriminator(), tmp_path / "d.safetensors", key_links=encoder.key_links, edge_step=0.05)))
    terms = [(1.0, advplan.JointPathLength(7)), (1.0, advplan.DiscriminatorCost(encoder, network))]
    bounded = advplan.WeightedSumCost(terms)
    unbounded = advplan.WeightedSumCost([*terms, (0.0, advplan.PythonCost(lambda prefixes: [0.0] * len(prefixes)))])
    assert bounded.length_lower_bound == 1.0 and unbounded.length_lower_bound == 0.0
    world = advplan.CollisionWorld(arm)
    world.add_obstacle("sphere", advplan.Shape.sphere(0.08), np.array([0.32, -0.62, 0.22]))  # across the straight line
    start, goal = np.zeros(7), np.array([0.6, 0.8, 0.2, 0.9, 0, 0, 0])
    # Informed sampling off for both: it needs the very bound the reference turns off.
    fields = LOOP_NEIGHBOURS if neighbours == "loop" else {"informed_sampling": False}
    settings = advplan.RrtStarSettings(max_iterations=400, range=0.5, resolution=0.05, seed=4, check_tree_every=100, **fields)
    fast, full = (advplan.RrtStar(settings).solve(advplan.PlanningProblem(world, start, goal, cost=c)) for c in (bounded, unbounded))
    assert fast.status == full.status == advplan.PlanStatus.exact
    assert fast.path.tobytes() == full.path.tobytes() and fast.cost == full.cost
    assert fast.stats.rewires == full.stats.rewires and fast.stats.motion_checks == full.stats.motion_checks
    assert fast.stats.cost_evaluations < full.stats.cost_evaluations / 2


def test_every_kernel_gives_the_same_bits(tmp_path: Path, record_property, cpu_levels: set[str]) -> None:
    """Every convolution kernel this CPU can run is offered (from /proc/cpuinfo's flags, not from the
    dispatcher's own test) and forced in turn: each agrees with PyTorch, and they agree bit for bit,
    so a seeded run plans the same on every CPU; an unknown or unsupported kernel is refused."""
    torch.manual_seed(1)
    model = D.Discriminator()
    network = advplan.DiscriminatorNetwork.load(str(D.export_discriminator(model, tmp_path / "d.safetensors",
                                                                           key_links=["shoulder", "elbow", "hand"])))
    kernels = advplan.DiscriminatorNetwork.available_kernels
    assert kernels == [level for level in ("v4", "v3", "v2") if level in cpu_levels], kernels
    assert network.kernel == kernels[0]
    record_property("kernels_run", ",".join(kernels))
    x = np.random.default_rng(0).normal(size=(37, 30, 6)).astype(np.float32)
    with torch.no_grad():
        reference = model(torch.from_numpy(x)).numpy()
    logits = {}
    for kernel in kernels:
        network.kernel = kernel
        assert network.kernel == kernel
        logits[kernel] = network.forward(x)
        np.testing.assert_allclose(logits[kernel], reference, atol=1e-5, rtol=0, err_msg=kernel)
    for kernel in kernels:
        np.testing.assert_array_equal(logits[kernel], logits[kernels[0]], err_msg=kernel)
    with pytest.raises(ValueError, match="no kernel 'avx9000' on this CPU"):
        network.kernel = "avx9000"


def test_an_ensemble_cost_is_the_mean_of_its_networks(tmp_path: Path, arm) -> None:
    encoder = advplan.MotionEncoder(arm, edge_step=0.1)
    networks = []
    for seed in range(3):
        torch.manual_seed(seed)
        networks.append(advplan.DiscriminatorNetwork.load(str(D.export_discriminator(
            D.Discriminator(), tmp_path / f"d{seed}.safetensors", key_links=encoder.key_links, edge_step=0.1))))
    path = np.array([[0.0] * 7, [0.4, 0.3, 0, 0.5, 0, 0, 0], [0.6, 0.9, 0.1, 0.7, 0, 0, 0]])
    ensemble = advplan.DiscriminatorCost(encoder, networks)
    singles = [advplan.DiscriminatorCost(encoder, n).evaluate_path(path) for n in networks]
    assert ensemble.networks == 3
    assert ensemble.evaluate_path(path) == pytest.approx(np.mean(singles), rel=1e-12)
    with pytest.raises(ValueError, match="no network"):
        advplan.DiscriminatorCost(encoder, [])

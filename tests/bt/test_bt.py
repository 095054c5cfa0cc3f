"""Behaviour-tree nodes on the bundled Franka: every leaf alone, the subtrees, namespaces."""

import subprocess
import sys

import numpy as np
import pytest

py_trees = pytest.importorskip("py_trees")

from mj_manipulator import bt  # noqa: E402
from mj_manipulator.core.transforms import make_pose, pose_inverse, rotation_about  # noqa: E402
from mj_manipulator.planning.cartesian_path import CartesianPathResult  # noqa: E402
from mj_manipulator.planning.result import PlanningResult, PlanStatus  # noqa: E402
from mj_manipulator.skills import motion_goals  # noqa: E402
from mj_manipulator.tsr import TSR  # noqa: E402

SUCCESS = py_trees.common.Status.SUCCESS
FAILURE = py_trees.common.Status.FAILURE
SCENE = {"objects": {"can": 2}, "fixtures": {"yellow_tote": [[0.0, 0.45, 0.0]]}}
NS = "/franka"


@pytest.fixture(autouse=True)
def clean_blackboard():
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


@pytest.fixture(scope="module")
def franka(model_source):
    from mj_manipulator.demos.franka_setup import build_franka_robot

    return build_franka_robot(SCENE, seed=1, model=model_source)


@pytest.fixture
def robot(franka):
    franka.reset(SCENE, seed=1)
    franka.rng = np.random.default_rng(1)
    return franka


@pytest.fixture
def session(robot):
    """Kinematic session with the /franka namespace set up; yields (robot, ctx, blackboard)."""
    with robot.session(physics=False) as ctx:
        board = bt.setup_blackboard(NS, robot, ctx, "franka", target="can")
        yield robot, ctx, board


def tick(node):
    """Tick a node or tree once and return its status."""
    node.tick_once()
    return node.status


def run_pickup():
    tree = bt.pickup(NS)
    assert tick(tree) is SUCCESS, failures(tree)
    return tree


def failures(tree):
    return [(n.name, n.feedback_message) for n in tree.iterate() if n.status is FAILURE]


# ---------------------------------------------------------------------------- package
def test_missing_py_trees_gives_a_clear_import_error():
    code = (
        "import sys; sys.modules['py_trees'] = None\n"
        "try:\n    import mj_manipulator.bt\nexcept ImportError as e:\n    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "mj-manipulator[bt]" in out.stdout


def test_ascii_tree_shows_the_flat_sequences():
    text = py_trees.display.ascii_tree(bt.pickup("/ur5e"))
    lines = text.strip().splitlines()
    assert "pickup /ur5e" in lines[0]
    leaves = [line.split("-->")[1].strip() for line in lines[1:]]
    assert leaves == [
        "GenerateGrasps", "PlanToPregrasp", "Retime", "Execute", "Approach", "Grasp", "Lift"
    ]  # fmt: skip
    place_lines = py_trees.display.ascii_tree(bt.place("/ur5e")).strip().splitlines()
    assert [line.split("-->")[1].strip() for line in place_lines[1:]] == [
        "GeneratePlaceTSRs", "PlanToPlace", "Retime", "Execute", "Release", "SafeRetract"
    ]  # fmt: skip
    # Flat: no composite below the root sequence.
    assert all(not child.children for child in bt.place("/ur5e").children)


def test_nodes_register_namespaced_keys():
    node = bt.PlanToTSRs("/left", "place_tsrs")
    keys = {k for k in node.blackboard.read} | {k for k in node.blackboard.write}
    assert {"/left/robot", "/left/context", "/left/arm", "/left/place_tsrs", "/left/path"} <= keys
    assert bt.key("/left", "grasp_tsrs") == "/left/grasp_tsrs"


@pytest.mark.parametrize("ns", ["franka", "/", "/fr anka", "/a//b", ""])
def test_bad_namespaces_are_rejected(ns):
    with pytest.raises(ValueError, match="ns must"):
        bt.Sync(ns)


def test_bad_node_arguments_raise():
    with pytest.raises(ValueError, match="exactly one"):
        bt.CartesianMove(NS, direction=[0, 0, 1], twist=[0, 0, 1, 0, 0, 0], distance=0.1)
    with pytest.raises(ValueError, match="direction"):
        bt.CartesianMove(NS, direction=[0, 0], distance=0.1)
    with pytest.raises(ValueError, match="distance"):
        bt.CartesianMove(NS, direction=[0, 0, 1], distance=-0.1)
    with pytest.raises(ValueError, match="frame"):
        bt.CartesianMove(NS, direction=[0, 0, 1], distance=0.1, frame="tool")
    with pytest.raises(ValueError, match="unknown blackboard key"):
        bt.PlanToTSRs(NS, "grasps")


def test_setup_blackboard_validates_and_resets(robot):
    with pytest.raises(ValueError, match="arm_name"):
        bt.setup_blackboard(NS, robot, object(), "left")
    board = bt.setup_blackboard(NS, robot, object(), "franka", destination="yellow_tote")
    board.path = np.zeros((2, 7))
    board = bt.setup_blackboard(NS, robot, object(), "franka")
    assert board.path is None and board.held is None and board.destination is None
    assert py_trees.blackboard.Blackboard.get("/franka/arm") == "franka"


def test_a_node_without_its_setup_keys_fails_instead_of_raising():
    node = bt.Sync(NS)
    assert tick(node) is FAILURE
    assert "/franka/context" in node.feedback_message


# ---------------------------------------------------------------------------- leaves
def test_generate_grasps_writes_matching_grasp_and_pregrasp_poses(session):
    robot, _, board = session
    node = bt.GenerateGrasps(NS)
    assert tick(node) is SUCCESS, node.feedback_message
    assert board.object == robot.find_objects("can")[0]
    assert 1 <= len(board.grasp_tsrs) == len(board.pregrasp_tsrs) <= robot.config.grasp_goals
    d = robot.config.pregrasp_distance
    for g, p in zip(board.grasp_tsrs, board.pregrasp_tsrs, strict=True):
        T_grasp, T_pre = g.sample(0), p.sample(0)
        # Same orientation, pregrasp backed off d along the grasp's approach axis (hand z).
        np.testing.assert_allclose(T_pre[:3, :3], T_grasp[:3, :3], atol=1e-12)
        np.testing.assert_allclose(T_grasp[:3, 3] - T_pre[:3, 3], d * T_grasp[:3, 2], atol=1e-12)
        # The fingers of a grasp straddle the can: the palm is within a hand length of it.
        can = robot.env.get_object_pose(board.object)[:3, 3]
        assert np.linalg.norm(T_grasp[:3, 3] - can) < 0.2


def test_generate_grasps_without_verification_offsets_whole_regions(session):
    robot, _, board = session
    board.target = "can_1"
    assert tick(bt.GenerateGrasps(NS, verify_approach=False, pregrasp_distance=0.05)) is SUCCESS
    assert board.object == "can_1"
    regions = robot.grasp_source.get_grasps("can_1", robot.arms["franka"].gripper.hand_type)
    assert len(board.grasp_tsrs) == len(regions)
    for g, p in zip(board.grasp_tsrs, board.pregrasp_tsrs, strict=True):
        for seed in range(5):  # same displacement sample -> poses 5 cm apart along hand z
            T_grasp, T_pre = g.sample(seed), p.sample(seed)
            np.testing.assert_allclose(T_pre, T_grasp @ make_pose(translation=[0, 0, -0.05]))


def test_generate_grasps_fails_for_unknown_or_absent_targets(session):
    _, _, board = session
    board.target = "teapot"
    node = bt.GenerateGrasps(NS)
    assert tick(node) is FAILURE and "unknown target" in node.feedback_message
    assert board.grasp_tsrs is None
    board.target = "yellow_tote_0"
    assert tick(node) is FAILURE and "container" in node.feedback_message


def test_plan_to_tsrs_reaches_a_goal_pose(session):
    robot, _, board = session
    arm = robot.arms["franka"]
    assert tick(bt.GenerateGrasps(NS)) is SUCCESS
    node = bt.PlanToTSRs(NS, "pregrasp_tsrs")
    assert tick(node) is SUCCESS, node.feedback_message
    path = board.path
    np.testing.assert_allclose(path[0], arm.get_joint_positions(), atol=1e-9)
    T_end = arm.forward_kinematics(path[-1])
    assert min(t.distance(T_end)[0] for t in board.pregrasp_tsrs) < 1e-3
    checker = robot.collision_checker("franka")
    assert all(checker.is_valid(q) for q in path)


def test_plan_to_tsrs_reports_the_planner_status(session):
    _, _, board = session
    board.place_tsrs = [TSR.from_pose(make_pose(translation=[3.0, 0.0, 0.5]))]
    node = bt.PlanToTSRs(NS, "place_tsrs", timeout=0.5)
    assert tick(node) is FAILURE
    status = node.feedback_message.split(":")[0]
    assert status.startswith("planning ")
    assert status.split()[1] in {s.value for s in PlanStatus} - {"success"}
    assert board.path is None


def test_plan_to_config_goes_home_and_reports_timeouts(session, monkeypatch):
    robot, _, board = session
    arm = robot.arms["franka"]
    home = robot.home_configuration("franka")
    arm.set_joint_positions(home + np.array([0.3, -0.2, 0.2, 0.2, 0.0, 0.2, 0.3]))
    node = bt.PlanToConfig(NS, configuration="home")
    assert tick(node) is SUCCESS, node.feedback_message
    np.testing.assert_allclose(board.path[-1], home, atol=1e-9)

    board.goal_config = home + 0.1
    assert tick(bt.PlanToConfig(NS)) is SUCCESS
    np.testing.assert_allclose(board.path[-1], home + 0.1, atol=1e-9)

    def timing_out(*args, **kwargs):
        return PlanningResult(PlanStatus.TIMEOUT, message="budget spent")

    monkeypatch.setattr(arm, "plan_to_configuration", timing_out)
    node = bt.PlanToConfig(NS, configuration=home)
    assert tick(node) is FAILURE
    assert node.feedback_message == "planning timeout: budget spent"
    assert board.path is None


def test_plan_to_config_rejects_a_goal_in_collision(session):
    robot, _, _ = session
    checker = robot.collision_checker("franka")
    home = robot.home_configuration("franka")
    lo, hi = robot.arms["franka"].get_joint_limits()
    rng = np.random.default_rng(0)
    bad = next(q for q in (rng.uniform(lo, hi) for _ in range(1000)) if not checker.is_valid(q))
    node = bt.PlanToConfig(NS, configuration=bad, timeout=0.5)
    assert tick(node) is FAILURE
    assert "goal_in_collision" in node.feedback_message
    np.testing.assert_allclose(robot.arms["franka"].get_joint_positions(), home)


def test_retime_respects_limits_and_speed_scale(session):
    robot, _, board = session
    arm = robot.arms["franka"]
    home = robot.home_configuration("franka")
    board.path = np.array([home, home + 0.3, home + np.array([0.5, 0.2, 0, 0, 0, 0.3, 0])])
    assert tick(bt.Retime(NS, speed_scale=1.0)) is SUCCESS
    fast = board.trajectory
    np.testing.assert_allclose(fast.positions[0], board.path[0], atol=1e-9)
    np.testing.assert_allclose(fast.positions[-1], board.path[-1], atol=1e-9)
    vmax = np.asarray(arm.config.kinematic_limits.velocity)
    assert np.all(np.abs(fast.velocities) <= vmax * 1.08)
    assert tick(bt.Retime(NS, speed_scale=0.5)) is SUCCESS
    assert board.trajectory.duration > 1.5 * fast.duration
    board.path = None
    node = bt.Retime(NS)
    assert tick(node) is FAILURE and "/franka/path is empty" in node.feedback_message


def _trajectory_to(robot, board, offset):
    home = robot.home_configuration("franka")
    board.path = np.array([home, home + offset])
    assert tick(bt.Retime(NS)) is SUCCESS
    return board.trajectory


def test_execute_runs_the_trajectory_to_its_end(session):
    robot, _, board = session
    traj = _trajectory_to(robot, board, 0.2)
    node = bt.Execute(NS)
    assert tick(node) is SUCCESS, node.feedback_message
    np.testing.assert_allclose(robot.arms["franka"].get_joint_positions(), traj.positions[-1])
    # Ticking again would jump back to the start: the node refuses instead of moving.
    assert tick(node) is FAILURE and "re-plan" in node.feedback_message
    np.testing.assert_allclose(robot.arms["franka"].get_joint_positions(), traj.positions[-1])


def test_execute_fails_when_execution_is_aborted(session):
    robot, ctx, board = session
    traj = _trajectory_to(robot, board, 0.4)
    ticks = []

    def abort_after_five(c):
        ticks.append(1)
        if len(ticks) == 5:
            c.abort("franka", "operator abort")

    ctx.add_tick_hook(abort_after_five)
    node = bt.Execute(NS)
    assert tick(node) is FAILURE
    ctx.remove_tick_hook(abort_after_five)
    assert node.feedback_message.startswith("execution aborted")
    q = robot.arms["franka"].get_joint_positions()
    assert np.max(np.abs(q - traj.positions[-1])) > 0.1  # stopped part way


def test_execute_fails_under_estop(session):
    robot, ctx, board = session
    _trajectory_to(robot, board, 0.2)
    ctx.estop("test")
    node = bt.Execute(NS)
    assert tick(node) is FAILURE
    ctx.clear_estop()
    assert "execution" in node.feedback_message
    np.testing.assert_allclose(
        robot.arms["franka"].get_joint_positions(), robot.home_configuration("franka")
    )


def test_cartesian_move_world_and_hand_directions(session):
    robot, _, _ = session
    arm = robot.arms["franka"]
    T0 = arm.get_ee_pose()
    assert tick(bt.CartesianMove(NS, direction=[0, 0, 1], distance=0.05)) is SUCCESS
    T1 = arm.get_ee_pose()
    np.testing.assert_allclose(T1[:3, 3] - T0[:3, 3], [0, 0, 0.05], atol=1e-4)
    np.testing.assert_allclose(T1[:3, :3], T0[:3, :3], atol=1e-4)
    node = bt.CartesianMove(NS, direction=[1, 0, 0], distance=0.03, frame="hand")
    assert tick(node) is SUCCESS, node.feedback_message
    T2 = arm.get_ee_pose()
    np.testing.assert_allclose(T2[:3, 3] - T1[:3, 3], 0.03 * T1[:3, 0], atol=1e-4)


def test_cartesian_move_twist_rotates_about_the_hand_axis(session):
    robot, _, _ = session
    arm = robot.arms["franka"]
    T0 = arm.get_ee_pose()
    node = bt.CartesianMove(NS, twist=[0, 0, 0, 0, 0, 1], distance=0.4, frame="hand")
    assert tick(node) is SUCCESS, node.feedback_message
    T1 = arm.get_ee_pose()
    np.testing.assert_allclose(T1[:3, 3], T0[:3, 3], atol=1e-4)
    np.testing.assert_allclose(T1[:3, :3], T0[:3, :3] @ rotation_about([0, 0, 1], 0.4), atol=1e-4)
    # Screw-free twist: 2 cm up in the world while turning 0.2 rad about world z.
    node = bt.CartesianMove(NS, twist=[0, 0, 0.1, 0, 0, 1.0], distance=0.02)
    assert tick(node) is SUCCESS, node.feedback_message
    T2 = arm.get_ee_pose()
    np.testing.assert_allclose(T2[:3, 3] - T1[:3, 3], [0, 0, 0.02], atol=1e-4)
    np.testing.assert_allclose(T2[:3, :3], rotation_about([0, 0, 1], 0.2) @ T1[:3, :3], atol=1e-4)


def test_cartesian_move_into_the_table_fails_or_stops_short(session):
    robot, _, _ = session
    arm = robot.arms["franka"]
    z0 = arm.get_ee_pose()[2, 3]
    node = bt.CartesianMove(NS, direction=[0, 0, -1], distance=1.0)
    assert tick(node) is FAILURE and "cartesian path failed" in node.feedback_message
    assert arm.get_ee_pose()[2, 3] == pytest.approx(z0, abs=1e-9)
    node = bt.CartesianMove(
        NS, direction=[0, 0, -1], distance=1.0, allow_partial=True, min_fraction=0.9
    )
    assert tick(node) is FAILURE and "covers" in node.feedback_message
    assert arm.get_ee_pose()[2, 3] == pytest.approx(z0, abs=1e-9)
    node = bt.CartesianMove(NS, direction=[0, 0, -1], distance=1.0, allow_partial=True)
    assert tick(node) is SUCCESS, node.feedback_message
    z1 = arm.get_ee_pose()[2, 3]
    assert 0.0 < z0 - z1 < 1.0
    assert robot.collision_checker("franka").is_valid(arm.get_joint_positions())


def test_safe_retract_moves_up(session):
    robot, _, _ = session
    arm = robot.arms["franka"]
    z0 = arm.get_ee_pose()[2, 3]
    node = bt.SafeRetract(NS, distance=0.04)
    assert tick(node) is SUCCESS, node.feedback_message
    assert arm.get_ee_pose()[2, 3] - z0 == pytest.approx(0.04, abs=1e-4)


def test_safe_retract_without_upward_motion_depends_on_clearance(session, monkeypatch):
    stuck = CartesianPathResult(False, None, 0.0, "no IK solution at 1/12 along the line")
    monkeypatch.setattr(motion_goals, "plan_cartesian_path", lambda *a, **k: stuck)
    # At home the closest pair is the arm's own wrist (link5-link7): 23 mm apart on the
    # Menagerie meshes, 11 mm on the built-in envelope, which is fitted around them.
    node = bt.SafeRetract(NS, clear_distance=0.008)
    assert tick(node) is SUCCESS and "already clear" in node.feedback_message
    # Bring the open fingers around a can: stuck there is a failure.
    monkeypatch.undo()
    assert tick(bt.GenerateGrasps(NS)) is SUCCESS
    for step in (bt.PlanToTSRs(NS, "pregrasp_tsrs"), bt.Retime(NS), bt.Execute(NS)):
        assert tick(step) is SUCCESS, step.feedback_message
    approach = bt.CartesianMove(NS, direction=[0, 0, 1], distance="pregrasp_distance", frame="hand")
    assert tick(approach) is SUCCESS
    monkeypatch.setattr(motion_goals, "plan_cartesian_path", lambda *a, **k: stuck)
    node = bt.SafeRetract(NS, clear_distance=0.02)
    assert tick(node) is FAILURE and "clearance is only" in node.feedback_message


def test_grasp_fails_on_an_empty_hand(session):
    robot, _, board = session
    node = bt.Grasp(NS)
    assert tick(node) is FAILURE
    assert "not between both fingers" in node.feedback_message
    assert board.held is None and robot.holding("franka") is None
    board.object = "can_0"  # far from the open hand at home
    node = bt.Grasp(NS, open_on_failure=True)
    assert tick(node) is FAILURE and node.feedback_message.startswith("can_0")
    assert robot.arms["franka"].gripper.get_position() < 0.05


def test_grasp_and_release_around_a_real_can(session):
    robot, _, board = session
    tree = run_pickup()
    grasp = next(n for n in tree.iterate() if n.name == "Grasp")
    assert grasp.feedback_message == f"holding {board.object}"
    assert board.held == board.object == robot.holding("franka")
    assert robot.gripper_has("franka", board.held)
    can = board.held
    release = bt.Release(NS)
    assert tick(release) is SUCCESS and release.feedback_message == f"released {can}"
    assert board.held is None and robot.holding("franka") is None
    assert robot.arms["franka"].gripper.get_position() < 0.05
    assert tick(release) is SUCCESS and "empty" in release.feedback_message


def test_generate_place_tsrs_carries_the_drop_zone_to_the_hand(session):
    robot, _, board = session
    node = bt.GeneratePlaceTSRs(NS)
    assert tick(node) is FAILURE and "not holding" in node.feedback_message
    run_pickup()
    board.destination = "yellow_tote"  # a type name resolves to the instance
    assert tick(node) is SUCCESS, node.feedback_message
    assert "yellow_tote_0" in node.feedback_message
    can = board.held
    T_object_ee = pose_inverse(robot.env.get_object_pose(can)) @ robot.arms["franka"].get_ee_pose()
    drops = robot.grasp_source.get_placements("yellow_tote_0", can)
    assert len(board.place_tsrs) == len(drops)
    for hand_tsr, drop in zip(board.place_tsrs, drops, strict=True):
        T_hand = hand_tsr.sample(7)
        assert drop.tsr.contains(T_hand @ pose_inverse(T_object_ee), tol=1e-6)
    board.destination = "shelf"
    assert tick(node) is FAILURE and "unknown destination" in node.feedback_message


def test_sync_recomputes_derived_state(session):
    robot, _, _ = session
    arm = robot.arms["franka"]
    q = robot.home_configuration("franka") + 0.2
    data = arm.env.data
    data.qpos[arm.joint_qpos_indices] = q  # raw write: the live site poses are now stale
    expected = arm.forward_kinematics(q)[:3, 3]
    assert np.linalg.norm(data.site_xpos[arm.ee_site_id] - expected) > 0.01
    assert tick(bt.Sync(NS)) is SUCCESS
    np.testing.assert_allclose(data.site_xpos[arm.ee_site_id], expected, atol=1e-9)


def test_check_not_near_config(session):
    robot, _, board = session
    node = bt.CheckNotNearConfig(NS, configuration="home", tolerance=0.01)
    assert tick(node) is FAILURE and "within" in node.feedback_message
    board.goal_config = robot.home_configuration("franka") + 0.05
    from_key = bt.CheckNotNearConfig(NS, tolerance=0.01)
    assert tick(from_key) is SUCCESS
    assert tick(bt.CheckNotNearConfig(NS, tolerance=0.06)) is FAILURE


# ---------------------------------------------------------------------------- subtrees
@pytest.mark.parametrize("physics", [False, True], ids=["kinematic", "physics"])
def test_pickup_then_place_puts_the_can_in_the_tote(robot, physics):
    with robot.session(physics=physics) as ctx:
        board = bt.setup_blackboard(
            NS, robot, ctx, "franka", target="can", destination="yellow_tote"
        )
        tree = py_trees.composites.Sequence(
            "pick and place", memory=True, children=[bt.pickup(NS), bt.place(NS)]
        )
        assert tick(tree) is SUCCESS, failures(tree)
        can = board.object
        assert can is not None
        assert robot.env.object_in_container(can, "yellow_tote_0")
        assert robot.holding("franka") is None and board.held is None
        assert can not in robot.find_objects()
        # Ticking again picks the other can, because the first is no longer on the worktop.
        assert tick(tree) is SUCCESS, failures(tree)
        assert board.object != can
        assert robot.env.object_in_container(board.object, "yellow_tote_0")


def test_pickup_stops_at_the_first_failure(session, monkeypatch):
    robot, _, _ = session
    arm = robot.arms["franka"]
    monkeypatch.setattr(
        arm, "plan_to_tsrs", lambda *a, **k: PlanningResult(PlanStatus.NO_IK, message="none")
    )
    tree = bt.pickup(NS)
    assert tick(tree) is FAILURE
    assert failures(tree) == [("PlanToPregrasp", "planning no_ik: none"), ("pickup /franka", "")]
    statuses = [c.status for c in tree.children]
    assert statuses[0] is SUCCESS and all(s is py_trees.common.Status.INVALID for s in statuses[2:])
    np.testing.assert_allclose(arm.get_joint_positions(), robot.home_configuration("franka"))


def test_two_namespaces_drive_two_robots_without_interfering(robot, model_source):
    from mj_manipulator.demos.franka_setup import build_franka_robot

    other = build_franka_robot(SCENE, seed=1, model=model_source)
    with robot.session(physics=False) as ctx_a, other.session(physics=False) as ctx_b:
        board_a = bt.setup_blackboard("/a", robot, ctx_a, "franka", target="can_0")
        board_b = bt.setup_blackboard("/b", other, ctx_b, "franka", target="can_1")
        tree = py_trees.composites.Parallel(
            "both",
            policy=py_trees.common.ParallelPolicy.SuccessOnAll(),
            children=[bt.pickup("/a"), bt.pickup("/b")],
        )
        assert tick(tree) is SUCCESS, failures(tree)
        assert robot.holding("franka") == board_a.held == "can_0"
        assert other.holding("franka") == board_b.held == "can_1"
        assert board_a.robot is robot and board_b.robot is other
        assert board_a.trajectory is not board_b.trajectory
        # Clearing one namespace leaves the other untouched.
        bt.setup_blackboard("/a", robot, ctx_a, "franka")
        assert board_a.object is None and board_b.object == "can_1"


# ---------------------------------------------------------------------------- recovery recipe
def go_home_tree(ns):
    """The docs' go-home recipe: succeed at once when home, else plan and move there."""
    already_home = py_trees.decorators.Inverter(
        "AlreadyHome", bt.CheckNotNearConfig(ns, configuration="home", tolerance=1e-3)
    )
    move_home = py_trees.composites.Sequence(
        "MoveHome",
        memory=True,
        children=[bt.PlanToConfig(ns, configuration="home"), bt.Retime(ns), bt.Execute(ns)],
    )
    return py_trees.composites.Selector("GoHome", memory=True, children=[already_home, move_home])


def pickup_with_retries(ns, attempts):
    """The docs' recovery recipe: on failure open, retract, go home, and try again."""
    back_off = py_trees.composites.Sequence(
        "BackOff",
        memory=True,
        children=[
            bt.Release(ns),
            bt.SafeRetract(ns),
            go_home_tree(ns),
            py_trees.behaviours.Failure("TryAgain"),
        ],
    )
    attempt = py_trees.composites.Selector(
        "PickupOrBackOff", memory=True, children=[bt.pickup(ns), back_off]
    )
    return py_trees.decorators.Retry("Retry", attempt, num_failures=attempts)


def test_selector_recovery_retries_after_a_failed_approach(session, monkeypatch):
    robot, _, board = session
    arm = robot.arms["franka"]
    real_plan = arm.plan_to_tsrs
    calls = []

    def fail_first(*args, **kwargs):
        calls.append(1)
        if len(calls) == 1:
            return PlanningResult(PlanStatus.TIMEOUT, message="first try")
        return real_plan(*args, **kwargs)

    monkeypatch.setattr(arm, "plan_to_tsrs", fail_first)
    tree = pickup_with_retries(NS, attempts=3)
    statuses = [tick(tree) for _ in range(2)]
    # Retry turns the first failure into RUNNING; the second tick succeeds.
    assert statuses == [py_trees.common.Status.RUNNING, SUCCESS]
    assert len(calls) == 2
    assert board.held is not None and robot.holding("franka") == board.held
    # Going home (can in hand): the selector skips the motion once the arm is home.
    home = go_home_tree(NS)
    assert tick(home) is SUCCESS
    np.testing.assert_allclose(arm.get_joint_positions(), robot.home_configuration("franka"))
    assert tick(home) is SUCCESS
    assert home.children[0].status is SUCCESS  # AlreadyHome

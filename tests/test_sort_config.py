"""The sort task's inputs: its [sort] table, the objects and starts of an episode, the next-object rule,
and the command line's answer to bad input (one line, exit 2, nothing written)."""
import json
import math
from dataclasses import replace

import numpy as np
import pytest

from lwr_control.cli import main
from lwr_control.config import SweepConfig
from lwr_control.sort.config import DEFAULT_CLASSES, SortClass, SortConfig, pan_corners, pan_layout
from lwr_control.sort.episodes import check_objects, check_starts, draw_episodes, draw_starts
from lwr_control.policies.demonstrator import via_point_to
from lwr_control.sort import aside
from lwr_control.sort.aside import GRIP, OFFSETS, _across, clearable, push_aside
from lwr_control.sort.config import BLADE_HALF
from lwr_control.sort.planner import BACK, CLEARANCE, OnTable, at_risk, next_object, touched
from lwr_control.sort.task import SortTask, check_reach
from lwr_control.world import Layout
from lwr_control.world.trash import trash_spec

PAPER, REST = DEFAULT_CLASSES


def _rest(**fields) -> dict:
    """The default 'rest' class as a TOML table, with some fields changed."""
    return {"name": "rest", "members": ["marker"], "center": [0.15, 0.58], "heading": 2.138, **fields}


def test_the_default_classes_and_pans():
    sort = SweepConfig().sort
    assert [c.name for c in sort.classes] == ["paper", "rest"]
    assert sort.class_of("cardboard").name == "paper" and sort.class_of("sponge").name == "rest"
    layout = Layout()
    for c in sort.classes:
        pan = pan_layout(layout, c)
        assert pan.in_dustpan(*c.center) and all(layout.on_table(*p) for p in pan_corners(pan))
        # the opening faces the start region: its centre lies on the way in, before the pan
        to_region = np.mean([sort.region_min, sort.region_max], axis=0) - np.array(c.center)
        heading = np.array([math.cos(c.heading), math.sin(c.heading)])
        assert to_region @ heading / np.linalg.norm(to_region) < -0.95


def test_a_place_just_past_a_pans_back_or_side_wall_may_count_as_in_it_and_one_before_its_opening_not():
    layout = Layout()
    pan = pan_layout(layout, SweepConfig().sort.classes[1])
    w, d = pan.dustpan_inner
    c, s = math.cos(pan.dustpan_heading), math.sin(pan.dustpan_heading)

    def at(along, across):
        return pan.dustpan_center[0] + c * along - s * across, pan.dustpan_center[1] + s * along + c * across

    for along, across in [(d / 2 + 0.015, 0.0), (0.0, w / 2 + 0.015), (0.0, -w / 2 - 0.015)]:
        assert not pan.in_dustpan(*at(along, across)) and pan.in_dustpan(*at(along, across), beyond_walls=0.02)
        assert not pan.in_dustpan(*at(along + 0.01 * np.sign(along), across + 0.01 * np.sign(across)), 0.02)
    assert not pan.in_dustpan(*at(-d / 2 - 0.005, 0.0), beyond_walls=0.02)  # before the opening
    assert pan.in_dustpan(*at(-d / 2 + 0.005, 0.0))


def test_no_push_comes_down_with_its_blade_on_a_pans_wall():
    layout, sort = Layout(), SweepConfig().sort
    pan = pan_layout(layout, sort.classes[0])
    (w, d), (t, _) = pan.dustpan_inner, pan.dustpan_wall
    c, s = math.cos(pan.dustpan_heading), math.sin(pan.dustpan_heading)

    def at(along, across):
        return pan.dustpan_center[0] + c * along - s * across, pan.dustpan_center[1] + s * along + c * across

    assert pan.dustpan_wall_gap(*at(d / 2 + t / 2, 0.0)) == 0.0 and pan.dustpan_wall_gap(*at(0.0, w / 2 + t / 2)) == 0.0
    assert pan.dustpan_wall_gap(*at(d / 2 + t + 0.03, 0.0)) == pytest.approx(0.03)      # behind the back wall
    assert pan.dustpan_wall_gap(*at(0.0, -w / 2 - t - 0.05)) == pytest.approx(0.05)     # beside a side wall
    assert pan.dustpan_wall_gap(*at(0.0, 0.0)) == pytest.approx(min(d / 2, w / 2))      # on its floor
    assert pan.dustpan_wall_gap(*at(-d / 2 - 0.03, w / 2 + t + 0.04)) == pytest.approx(0.05)  # off a front corner
    task = SortTask(sort, layout, ["marker", "sponge"], [(0.45, 0.0), (0.55, 0.05)])
    # seed 2's episode 10 (oracle): a marker knocked beside the paper pan, swept towards the rest pan
    # from a via point by the pan's front corner; the blade, across that push, came down on the side
    # wall (a following-error stop)
    rest_goal = task.goals["rest"][:2]
    assert not task._reachable((0.639, -0.311), rest_goal)
    assert task._reachable((0.639, -0.20), rest_goal)
    # 4 cm in front of a side wall's end: with the blade along the opening, no wall in the way; with
    # the blade along the side wall, on it
    corner = np.array(at(-d / 2 - 0.04, w / 2 + t / 2))
    assert task._reachable(corner, corner + 0.3 * np.array([-c, -s]))
    assert not task._reachable(corner, corner + 0.3 * np.array([s, -c]))


def test_no_push_aside_starts_with_the_arm_stretched_out():
    # pushes aside are quick: from via points 0.69-0.70 m out, the brake's rest pose left the workspace
    config = SweepConfig()
    pool = [m for c in config.sort.classes for m in c.members]
    asides = 0
    for names, starts in draw_episodes(40, 10, config.sort, pool, 3):
        task = SortTask(config.sort, config.scene, names, starts)
        objects = [OnTable(i, tuple(xy), trash_spec(name).footprint_radius(),
                           tuple(task.goals[config.sort.class_of(name).name][:2]))
                   for i, (name, xy) in enumerate(zip(names, starts))]
        for obj in objects:
            for via in aside._vias(0.09):
                for _, pose, _, aim in aside._around(objects, via, task.may_rest, task._reachable, {obj.index}):
                    asides += 1
                    assert np.hypot(*via_point_to(pose[:2], aim, via)[0]) <= aside.ASIDE_REACH
    assert asides > 1000


@pytest.mark.parametrize("sort, message", [
    (dict(classes=(PAPER,)), "at least two classes"),
    (dict(classes=(PAPER, _rest(members=["banana"]))), "unknown object 'banana'"),
    (dict(classes=(PAPER, _rest(members=["cardboard"]))), "in both 'paper' and 'rest'"),
    (dict(classes=(PAPER, _rest(name="paper"))), "'paper' is given twice"),
    (dict(classes=(PAPER, {"name": "rest", "members": ["marker"]})), "exactly the fields"),
    (dict(classes=(PAPER, _rest(center=[0.15, math.nan]))), "'center'"),
    (dict(classes=(PAPER, _rest(heading="up"))), "'heading'"),
    (dict(max_objects=7), "'sort.max_objects'"),
    (dict(approach_lift=0.02), "'sort.approach_lift'"),
    (dict(min_spacing=0.0), "'sort.min_spacing'"),
    (dict(region_min=(0.7, 0.0), region_max=(0.6, 0.1)), "'sort.region_min'"),
])
def test_a_bad_sort_table_names_its_field(sort, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        SweepConfig(sort=SortConfig(**sort))


@pytest.mark.parametrize("rest, message", [
    (SortClass("rest", ("marker",), (0.52, 0.0), 2.1), "overlaps the start region"),
    (SortClass("rest", ("marker",), (0.4, -0.4), 2.1), "collection points of 'paper' and 'rest' overlap"),
    (SortClass("rest", ("marker",), (0.5, 0.74), 2.1), "does not lie on the table"),
    (SortClass("rest", ("marker",), (1.5, 0.0), 2.1), r"\('rest'\): the collection point at \(1.5, 0.0\) does not lie"),
    (SortClass("rest", ("marker",), (0.75, 0.22), 1.75), "under the blade at 'sort.home'"),
])
def test_collection_points_are_checked_against_the_scene(rest, message):
    with pytest.raises(ValueError, match=message):
        SweepConfig(sort=SortConfig(classes=(PAPER, rest)))


def test_the_sort_table_reads_from_toml(tmp_path):
    path = tmp_path / "sort.toml"
    path.write_text("[sort]\nmin_spacing = 0.13\n[[sort.classes]]\nname = 'paper'\nmembers = ['paper_ball']\n"
                    "center = [0.37, -0.45]\nheading = -1.95\n[[sort.classes]]\nname = 'rest'\n"
                    "members = ['marker', 'sponge']\ncenter = [0.15, 0.58]\nheading = 2.14\n")
    sort = SweepConfig.from_toml(path).sort
    assert sort.min_spacing == 0.13 and sort.class_of("sponge").center == (0.15, 0.58)
    path.write_text("[sort]\nclasses = [{name = 'paper', members = ['paper_ball'], center = [0.37, -0.45], "
                    "heading = -1.95}]\n")
    with pytest.raises(ValueError, match=f"config file {path}: .*at least two classes"):
        SweepConfig.from_toml(path)


def test_a_collection_point_out_of_reach_is_refused(lwr_ik):
    check_reach(lwr_ik, Layout(), SortConfig())
    far = SortConfig(classes=(PAPER, SortClass("rest", ("marker",), (0.9, 0.5), 2.6)))
    with pytest.raises(ValueError, match="collection point of 'rest' .* out of the arm's reach"):
        check_reach(lwr_ik, Layout(), far)


def test_objects_and_starts_are_checked():
    sort, layout = SortConfig(), Layout()
    assert check_objects(sort, ["marker", "cardboard"]) == ("marker", "cardboard")
    for names, message in ((["marker", "marker"], "marker given twice"), (["banana"], "unknown object"),
                           (list(sort.members), "5 objects; 1 to 4 fit")):
        with pytest.raises(ValueError, match=message):
            check_objects(sort, names)
    with pytest.raises(ValueError, match="marker and sponge are at the same place"):
        check_starts(sort, layout, ["marker", "sponge"], [(0.5, 0.0), (0.52, 0.01)])
    with pytest.raises(ValueError, match="starts in the collection point of 'paper'"):
        check_starts(sort, layout, ["marker"], [PAPER.center])
    with pytest.raises(ValueError, match="off the table"):
        check_starts(sort, layout, ["marker"], [(1.2, 0.0)])


def test_drawn_episodes_repeat_with_the_seed_and_keep_their_rules():
    sort = SortConfig()
    a, b = draw_episodes(10, 4, sort, sort.members, 3), draw_episodes(10, 4, sort, sort.members, 3)
    assert all(na == nb and np.array_equal(sa, sb) for (na, sa), (nb, sb) in zip(a, b))
    for names, starts in a:
        assert len(set(names)) == 3 and len({sort.class_of(n).name for n in names}) == 2
        assert min(np.hypot(*(starts[i] - starts[j])) for i in range(3) for j in range(i + 1, 3)) >= sort.min_spacing
        assert np.all((starts >= sort.region_min) & (starts <= sort.region_max))
    with pytest.raises(ValueError, match="do not fit in the sort region"):
        draw_starts(np.random.default_rng(0), SortConfig(min_spacing=0.5), 3)
    with pytest.raises(ValueError, match="of one class"):
        draw_episodes(1, 0, sort, ["marker", "sponge"], 2)


def test_the_next_object_is_the_one_that_pushes_no_other_into_the_wrong_pan():
    goal_paper, goal_rest = (0.45, -0.36), (0.45, 0.36)
    paper = OnTable(0, (0.50, 0.05), 0.03, goal_paper)  # the rest object lies on its way to the -y pan
    rest = OnTable(1, (0.49, -0.06), 0.03, goal_rest)   # the paper object on its way to the +y pan
    clear = OnTable(2, (0.64, -0.08), 0.03, goal_paper)  # nothing lies on its way
    objects = [paper, rest, clear]
    assert [at_risk(o, objects, 0.09) for o in objects] == [(1, 0), (1, 0), (0, 0)]
    assert next_object((0.50, 0.05), objects, 0.09) == 2  # although the others lie nearer the tool
    assert next_object((0.50, 0.05), objects, 0.09, candidates=[paper, rest]) == 0  # equal risk: nearer
    # an object of the pan's own class on the way is a lesser risk: it belongs there
    assert at_risk(paper, [paper, OnTable(1, (0.49, -0.06), 0.03, goal_paper)], 0.09) == (0, 1)
    # unless the blade's end would knock it aside: at the corridor's edge, or across the via point
    via, _ = via_point_to(goal_paper, paper.xy, 0.09)
    along = (np.array(goal_paper) - via) / np.linalg.norm(np.array(goal_paper) - via)
    side = np.array([-along[1], along[0]])
    edge = OnTable(1, tuple(via + 0.2 * along + (BLADE_HALF - 0.01) * side), 0.03, goal_paper)
    behind = OnTable(1, tuple(via + 0.01 * along), 0.03, goal_paper)
    assert at_risk(paper, [paper, edge], 0.09) == (1, 0) and at_risk(paper, [paper, behind], 0.09) == (1, 0)
    # no risk: the shortest way
    near, far = OnTable(0, (0.45, 0.0), 0.03, goal_paper), OnTable(1, (0.62, 0.0), 0.03, goal_paper)
    assert next_object((0.60, 0.30), [far, near], 0.09) == 1 and next_object((0.45, 0.1), [far, near], 0.09) == 0
    assert next_object((0.45, 0.0), [], 0.09) is None


def test_the_blade_sweeps_a_rectangle_from_just_behind_its_via_point_to_the_goal():
    goal = (0.45, -0.36)
    obj = OnTable(0, (0.50, 0.05), 0.03, goal)
    via, _ = via_point_to(goal, obj.xy, 0.09)
    back = (via - goal) / np.linalg.norm(via - goal)   # behind the blade at its via point
    side = np.array([-back[1], back[0]])

    def other(xy, radius=0.02):
        return OnTable(1, tuple(xy), radius, (0.45, 0.36))

    reach = 0.02 + CLEARANCE  # the other's footprint and the clearance
    # behind the blade's back at V, within BLADE_HALF of V (a rounded corridor's): out of the way
    assert touched(obj, [obj, other(via + (BACK + reach + 0.005) * back)], 0.09) == []
    assert touched(obj, [obj, other(via + (BACK + reach - 0.005) * back)], 0.09) != []
    # beside the push, along all its length: in the way up to BLADE_HALF + its footprint + CLEARANCE
    for u in (0.0, 0.2, 0.4):
        point = via - u * back
        assert touched(obj, [obj, other(point + (BLADE_HALF + reach - 0.005) * side)], 0.09) != []
        assert touched(obj, [obj, other(point - (BLADE_HALF + reach + 0.005) * side)], 0.09) == []


def test_a_push_aside_may_meet_its_object_beside_the_blades_centre(monkeypatch):
    # seed 2's episode 8 once its sponge was swept: a paper ball and a marker side by side at the
    # start region's near edge; every push of one centred on it touches the other with the blade
    task = SortTask(SortConfig(), Layout(), ["paper_ball", "marker"], [(0.424, 0.06), (0.443, -0.069)])
    paper = OnTable(0, (0.424, 0.06), 0.022, tuple(task.goals["paper"][:2]))
    marker = OnTable(1, (0.443, -0.069), 0.028, tuple(task.goals["rest"][:2]))
    objects, rules = [paper, marker], (task.may_rest, task._reachable)
    assert at_risk(paper, objects, 0.09)[0] == 1 and at_risk(marker, objects, 0.09)[0] == 1
    index, pose, aim, via = push_aside(marker, objects, 0.09, *rules)
    pushed = objects[index]
    direction = np.array([math.cos(pose[2]), math.sin(pose[2])])
    offset = np.asarray(aim) - pushed.xy
    # the blade's centre passes beside the object's, across the push, by one of OFFSETS, the object's
    # footprint still GRIP inside the blade's end; its end pose lies on that line
    assert abs(offset @ direction) < 1e-9 and np.isclose(np.linalg.norm(offset), np.abs(OFFSETS)).any()
    assert 0 < np.linalg.norm(offset) <= BLADE_HALF - pushed.radius - GRIP
    along = np.asarray(pose[:2]) - aim
    assert abs(along[0] * direction[1] - along[1] * direction[0]) < 1e-9
    # that push touches no other object, and the table is then cleared by clean sweeps
    assert touched(OnTable(index, aim, pushed.radius, pushed.goal_xy), objects, 0.09, pose[:2]) == []
    spot = np.asarray(pose[:2]) - offset + (pushed.radius + 0.005) * direction
    after = [OnTable(o.index, tuple(spot), o.radius, o.goal_xy) if o.index == index else o for o in objects]
    assert clearable(after, 0.09, *rules)
    assert via == 0.09
    # with the blade centred on its object only, coming down as far behind it as a sweep's, no push
    # parts them
    monkeypatch.setattr(aside, "OFFSETS", (0.0,))
    monkeypatch.setattr(aside, "CLOSE_VIA", 0.09)
    assert push_aside(marker, objects, 0.09, *rules) is None


def test_a_push_aside_comes_down_closer_behind_its_object_where_a_sweeps_way_touches_another(monkeypatch):
    # seed 1's episode 8: three objects about 13 cm apart, each in another's way; coming down 9 cm
    # behind any of them, the blade touches another, and the rule's sweep carried the cardboard
    # into the rest pan
    names, starts = ["cardboard", "marker", "sponge"], [(0.575, 0.079), (0.469, 0.008), (0.595, -0.058)]
    task = SortTask(SortConfig(), Layout(), names, starts)
    objects = [OnTable(i, xy, trash_spec(name).footprint_radius(), tuple(task.goals[task.sort.class_of(name).name][:2]))
               for i, (name, xy) in enumerate(zip(names, starts))]
    rules = (task.may_rest, task._reachable)
    assert all(at_risk(o, objects, 0.09)[0] for o in objects) and not clearable(objects, 0.09, *rules)
    index, pose, aim, via = push_aside(objects[0], objects, 0.09, *rules)
    assert via == aside.CLOSE_VIA < 0.09
    pushed = objects[index]
    direction = np.array([math.cos(pose[2]), math.sin(pose[2])])
    # its way, from CLOSE_VIA behind its aim, touches no other object; then one more push round an
    # object and clean sweeps clear the table
    assert touched(replace(pushed, xy=aim), objects, via, pose[:2]) == []
    spot = np.asarray(pose[:2]) - (np.asarray(aim) - pushed.xy) + (pushed.radius + 0.005) * direction
    after = [replace(o, xy=tuple(spot)) if o.index == index else o for o in objects]
    assert clearable(after, 0.09, *rules, 1, {0, 1, 2} - {index})
    monkeypatch.setattr(aside, "CLOSE_VIA", 0.09)
    assert push_aside(objects[0], objects, 0.09, *rules) is None


def test_two_objects_in_each_others_way_are_parted_by_a_push_aside():
    goal_paper, goal_rest = (0.45, -0.36), (0.45, 0.36)
    paper = OnTable(0, (0.56, 0.053), 0.022, goal_paper)
    rest = OnTable(1, (0.619, -0.062), 0.028, goal_rest)
    objects = [paper, rest]
    assert at_risk(paper, objects, 0.09)[0] == 1 and at_risk(rest, objects, 0.09)[0] == 1
    index, (x, y, yaw), _, _ = push_aside(rest, objects, 0.09, lambda xy, r: True, lambda xy, toward: True)
    assert index == 0  # the blocker of the rest object's way, the paper ball, moves
    # where it comes to rest (ahead of the blade's end pose) it is out of the rest object's way
    moved = OnTable(0, (x + 0.027 * np.cos(yaw), y + 0.027 * np.sin(yaw)), 0.022, goal_paper)
    assert touched(rest, [moved, rest], 0.09) == []
    # no spot allowed: no push aside
    assert push_aside(rest, objects, 0.09, lambda xy, r: False, lambda xy, toward: True) is None


def test_a_pair_that_no_push_across_can_part_is_parted_by_a_push_round_an_object():
    # side by side along the pushes (seed 2's episode 3 once its bottle cap was swept): a push across
    # either corridor would end beyond the blade's reach or too near the other object
    task = SortTask(SortConfig(), Layout(), ["sponge", "paper_ball"], [(0.59, -0.052), (0.58, 0.08)])
    sponge = OnTable(0, (0.59, -0.052), 0.054, tuple(task.goals["rest"][:2]))
    paper = OnTable(1, (0.58, 0.08), 0.022, tuple(task.goals["paper"][:2]))
    objects, rules = [sponge, paper], (task.may_rest, task._reachable)
    assert at_risk(paper, objects, 0.09)[0] == 1 and at_risk(sponge, objects, 0.09)[0] == 1
    assert not clearable(objects, 0.09, *rules) and not list(_across(paper, objects, 0.09, 0.09, *rules))
    # one push round an object, of either, then clean sweeps clear it
    assert clearable(objects, 0.09, *rules, 1, {0, 1}) and not clearable(objects, 0.09, *rules, 1, set())
    index, (x, y, yaw), aim, via = push_aside(paper, objects, 0.09, *rules)
    spot = np.array([x, y]) + (objects[index].radius + 0.005) * np.array([np.cos(yaw), np.sin(yaw)])
    after = [OnTable(o.index, tuple(spot), o.radius, o.goal_xy) if o.index == index else o for o in objects]
    assert task.may_rest(spot, objects[index].radius) and clearable(after, 0.09, *rules)  # clean sweeps clear it
    # a push of objects whose time still fits one is preferred; where none fits, any object is pushed
    assert push_aside(paper, objects, 0.09, *rules, within=set()) == (index, (x, y, yaw), aim, via)
    assert push_aside(paper, objects, 0.09, lambda xy, r: False, rules[1]) is None  # no spot allowed


def _main(argv, capsys):
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own errors
        rc = exc.code
    return rc, capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["run", "--task", "sort", "--objects", "paper_ball,sponge", "--policy", "convrnn"], "runs with --policy cnn"),
    (["run", "--task", "sort", "--objects", "paper_ball,sponge", "--weights", "none.npz"],
     "detector weights not found: none.npz"),
    (["run", "--task", "sort", "--objects", "paper_ball,sponge", "--policy", "teacher", "--weights", "w.npz"],
     "--weights names the network of --policy cnn; --policy teacher takes none"),
    (["run", "--task", "sort", "--objects", "paper_ball,banana"], "unknown object 'banana'"),
    (["run", "--task", "sort", "--objects", "paper_ball,cardboard,marker,sponge,bottle_cap"], "fit on the table"),
    (["run", "--task", "sort", "--objects", "paper_ball,sponge", "--trash-rel", "0.5", "0.5", "--trash-rel", "0.5",
      "0.52"], "are at the same place"),
    (["run", "--task", "sort", "--objects", "paper_ball,sponge", "--trash-rel", "0.5", "0.5"], "one per object"),
    (["run", "--task", "sort", "--objects", "paper_ball,sponge", "--disturb", "1:0.1:0:marker"], "'marker' is not one"),
    (["run", "--task", "sort", "--objects", "paper_ball", "--disturb", "99:0.1:0"], "after the episode's last"),
    (["run", "--task", "sort"], "needs --objects"),
    (["run", "--objects", "paper_ball,sponge"], "--objects is for --task sort"),
    (["run", "--disturb", "1:0.1:0:marker"], "OBJECT is for --task sort"),
    (["eval", "--task", "sort", "--objects", "marker,sponge"], "of one class"),
    (["eval", "--task", "sort", "--objects-per-episode", "5"], "--objects-per-episode: 5"),
    (["eval", "--task", "sort", "--policy", "demo"], "runs with --policy cnn"),
    (["eval", "--task", "sort", "--policy", "convrnn", "--weights", "w.npz"], "runs with --policy cnn"),
    (["eval", "--task", "sort", "--weights", "none.npz", "--out", "ev"], "detector weights not found: none.npz"),
    (["eval", "--task", "sort", "--address", "127.0.0.1:1"], "--address is for --backend ray"),
    (["eval", "--task", "sort", "--disturb-rate", "0.5", "--push-style", "hand"], "--push-style hand is not there"),
    (["eval", "--objects-per-episode", "3"], "is for --task sort"),
    (["run", "--task", "sort", "--objects", "paper_ball,sponge", "--trash-xy", "0.5", "0", "--trash-xy", "0.02", "0"],
     "--trash-xy: sponge at (0.020, 0.000) m overlaps the arm's base"),
])
def test_bad_sort_input_is_one_line_and_exit_2(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, err = _main(argv, capsys)
    assert rc == 2 and message in err and len(err.strip().splitlines()) == 1, err
    assert not any(tmp_path.iterdir())  # nothing written


def _two_classes(path, rest_center=(0.45, 0.38), rest_heading=1.753) -> None:
    """A [sort] table of two classes, the marker in neither."""
    path.write_text("\n".join([
        "[[sort.classes]]", 'name = "paper"', 'members = ["paper_ball", "cardboard"]',
        "center = [0.45, -0.38]", "heading = -1.753",
        "[[sort.classes]]", 'name = "rest"', 'members = ["bottle_cap", "sponge"]',
        f"center = [{rest_center[0]}, {rest_center[1]}]", f"heading = {rest_heading}", ""]))


def test_an_object_the_sort_table_of_config_leaves_out_is_named_with_its_option(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _two_classes(tmp_path / "two.toml")
    rc, err = _main(["run", "--task", "sort", "--config", "two.toml", "--objects", "sponge,marker"], capsys)
    assert rc == 2 and "--objects: object 'marker' is in no sort class" in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["two.toml"]


def test_lwr_eval_sorts_into_the_collection_points_of_config(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _two_classes(tmp_path / "two.toml")
    rc, err = _main(["eval", "--task", "sort", "--policy", "teacher", "--config", "two.toml", "--episodes", "1",
                     "--objects-per-episode", "2", "--workers", "1", "--out", "ev"], capsys)
    assert rc == 0, err
    settings, summary = (json.loads((tmp_path / "ev" / name).read_text()) for name in ("run.json", "summary.json"))
    assert settings["sort"]["classes"][1]["center"] == [0.45, 0.38]
    assert summary["objects"] == ["paper_ball", "cardboard", "bottle_cap", "sponge"]   # the file's members
    assert summary["safety"]["violations"] == 0


def test_lwr_eval_refuses_a_config_whose_collection_point_is_out_of_reach_before_any_episode(capsys, tmp_path,
                                                                                             monkeypatch):
    monkeypatch.chdir(tmp_path)
    _two_classes(tmp_path / "far.toml", rest_center=(0.9, 0.5), rest_heading=2.6)
    rc, err = _main(["eval", "--task", "sort", "--config", "far.toml", "--episodes", "1", "--out", "ev"], capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert "config file far.toml:" in err and "collection point of 'rest' at (0.9, 0.5) is out of the arm's reach" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["far.toml"]

"""The stormpy bridge: models stormpy builds from the PRISM case studies it ships, and the plan's induced chain
built as a stormpy DTMC.

These tests build stormpy models and read their arrays; they never ask Storm to model-check (Storm's numbers
against the planner's are scripts/check_stormpy_bridge.py's job, see docs/results.md). CI installs stormpy and
sets LCMDP_REQUIRE_STORMPY=1, so there they run (a missing stormpy fails them); elsewhere they are skipped
without stormpy.
"""

import importlib.util
import os

import numpy as np
import pytest

import lcmdp
from conftest import FORK_SETTINGS, ROOT, fork_arrays

if os.environ.get("LCMDP_REQUIRE_STORMPY") == "1":
    import stormpy  # noqa: F401  (CI: the tests must run)
else:
    stormpy = pytest.importorskip("stormpy")
import stormpy.developer as dev  # noqa: E402
import stormpy.examples.files as files  # noqa: E402

FILES = os.path.join(files.testfile_dir)


def build(source, choice_labels=True):
    """A PRISM file built by stormpy as the project's export script builds it: every label, every reward model,
    choice labels."""
    program = stormpy.parse_prism_program(source, prism_compatibility=True)
    options = stormpy.BuilderOptions(build_full=True)
    options.set_build_choice_labels(choice_labels)
    options.set_build_all_labels()
    options.set_build_all_reward_models(True)
    return stormpy.build_model(program, options=options)


def export(model, path, precision=None):
    """Storm's DRN export (`precision`: significant digits; Storm's default is 10)."""
    options = dev.DirectEncodingExporterOptions()
    if precision is not None:
        options.output_precision = precision
    dev.export_sparse_model_as_drn(model, str(path), options)
    return str(path)


def arrays(m):
    indptr, indices, data = m.transitions()
    return dict(
        states=m.num_states,
        choices_per_state=list(m.choices_per_state),
        indptr=list(indptr),
        indices=list(indices),
        data=list(data),
        costs=list(m.costs()),
        cost_names=list(m.cost_names),
        labels=[sorted(x) for x in m.labels],
        goal=list(m.goal),
        initial=list(m.initial),
        action_names=list(m.action_names),
    )


def export_script():
    """scripts/export_prism_cases.py, whose programs made the shipped configs/models/*.drn."""
    spec = importlib.util.spec_from_file_location("export_prism_cases", ROOT / "scripts" / "export_prism_cases.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# (PRISM file under stormpy's examples, goal label, choice labels): every terminal state is labelled with the goal
# label, except in brp (35 terminal states, none of them among the 32 labelled `target`).
CASES = [
    ("mdp/csma2-2.nm", "all_delivered", True),
    ("mdp/leader4.nm", "elected", True),
    ("mdp/coin2-2.nm", "finished", True),
    ("mdp/coin2-2.nm", "finished", False),
    ("mdp/two_dice.nm", "done", True),
    ("dtmc/die.pm", "done", True),
    ("dtmc/brp-16-2.pm", "target", True),
]


@pytest.mark.parametrize("path,goal,labels", CASES)
def test_from_stormpy_is_the_drn_route(path, goal, labels, tmp_path):
    model = build(os.path.join(FILES, path), labels)
    # With all 17 digits in the file the two routes give identical arrays (Storm's default of 10 digits rounds
    # 0.98000000000000009 to 0.98: the DRN route is then off by 1 ulp there, see the next test).
    drn = lcmdp.read_drn(export(model, tmp_path / "m.drn", precision=17), goal)
    ours = lcmdp.from_stormpy(model, goal=goal, terminal="keep")
    assert arrays(ours) == arrays(drn)
    terminal = [s for s in range(model.nr_states) if model.is_sink_state(s)]
    default = lcmdp.from_stormpy(model, goal=goal)
    if path.startswith("dtmc/brp"):
        # Its 35 terminal states are not `target` (32 states): the default makes them goals too, keep leaves them
        # traps.
        assert sum(ours.goal) == 32 and len(terminal) == 35 and sum(default.goal) == 32 + 35
        assert not set(terminal) & set(np.flatnonzero(ours.goal))
        with pytest.raises(lcmdp.Error, match=r"from_stormpy: state \d+ is terminal .*\(35 such states"):
            lcmdp.from_stormpy(model, goal=goal, terminal="error")
    else:
        # Storm's own sink test agrees with ours, and every terminal state carries the goal label.
        assert sorted(np.flatnonzero(default.goal)) == sorted(np.flatnonzero(ours.goal))
        assert set(terminal) <= set(np.flatnonzero(default.goal))
        assert arrays(default) == arrays(ours)
    # Without a goal label the terminal states are the goals.
    assert sorted(np.flatnonzero(lcmdp.from_stormpy(model).goal)) == terminal


def test_storms_default_precision_rounds_the_drn_route(tmp_path):
    model = build(os.path.join(FILES, "dtmc/brp-16-2.pm"))
    drn = arrays(lcmdp.read_drn(export(model, tmp_path / "m.drn"), "target"))
    ours = arrays(lcmdp.from_stormpy(model, goal="target", terminal="keep"))
    a, b = np.array(ours.pop("data")), np.array(drn.pop("data"))
    assert ours == drn
    assert 0 < np.abs(a - b).max() <= 1e-10  # 10 significant digits


@pytest.fixture(scope="module")
def shipped(tmp_path_factory):
    """The shipped PRISM cases rebuilt by stormpy from the export script's programs: name -> (model, goal)."""
    script = export_script()
    out = {}
    for name, case in script.CASES.items():
        path = tmp_path_factory.mktemp(name) / f"{name}.nm"
        path.write_text(case["program"]())
        out[name] = (build(str(path)), case["goal"])
    return out


# The settings of configs/coin2_16.toml and configs/firewire.toml.
SHIPPED = {
    "coin2_16": dict(objective={"minimize": "steps"}, specs=[("heads", "F heads", 0.505, "ltl")], bounds={"work1": 1000}),
    "firewire": dict(
        objective={"maximize": "time"}, specs=[("node1_root", "F node1_root", 0.6, "ltl")], bounds={"time_sending": 5}
    ),
}


@pytest.mark.parametrize("name", ["coin2_16", "firewire"])
def test_plans_on_the_shipped_cases_equal_the_drn_route(name, shipped, tmp_path):
    model, goal = shipped[name]
    settings = dict(SHIPPED[name], simulation={"trajectories": 0})
    cost = list(settings["objective"].values())[0]
    ours = lcmdp.plan(lcmdp.from_stormpy(model, goal=goal), **settings)
    exact = lcmdp.plan(lcmdp.read_drn(export(model, tmp_path / "m.drn", precision=17), goal), **settings)
    assert ours.certified and exact.certified
    assert ours.evaluation.costs == exact.evaluation.costs  # identical models, identical runs
    assert abs(ours.objective - exact.objective) <= 1e-12 * abs(exact.objective)
    # The shipped file (Storm's 10 digits) is the same model up to its rounding.
    shipped_drn = lcmdp.plan(lcmdp.read_drn(ROOT / "configs" / "models" / f"{name}.drn", goal), **settings)
    assert arrays(shipped_drn.model)["states"] == arrays(ours.model)["states"]
    assert shipped_drn.certified
    diff = abs(shipped_drn.evaluation.costs[cost] - ours.evaluation.costs[cost])
    assert diff <= 1e-6 * abs(ours.objective), diff


def test_a_named_regex_spec_plans_as_ltl(shipped):
    """Multi-character labels in the regex form (`{heads}`, `"heads"`) plan as the LTL spec on coin2_16."""
    model, goal = shipped["coin2_16"]
    m = lcmdp.from_stormpy(model, goal=goal)
    common = dict(objective="steps", bounds={"work1": 1000}, simulation={"trajectories": 0})
    ltl = lcmdp.plan(m, specs=[("heads", "F heads", 0.505, "ltl")], **common)
    for text in [".*{heads}.*", '.*"heads".*']:
        named = lcmdp.plan(m, specs=[("heads", text, 0.505, "regex")], **common)
        assert named.certified and named.objective == ltl.objective, text
        assert named.report["automata"]["heads"]["states"] == ltl.report["automata"]["heads"]["states"], text


def test_transition_rewards_are_folded_into_expected_choice_costs():
    """A hand-built MDP: state 0 has `a` (to 1 w.p. 1/4, to 2 w.p. 3/4; transition rewards 4 and 8) and `b` (to 2;
    state-action reward 2); state 0 has state reward 1; state 1 goes to 2; state 2 is terminal. By hand, the
    costs are a: 1 + (4/4 + 8 * 3/4) = 8, b: 1 + 2 = 3, state 1's choice 0."""
    from stormpy import datastructures as ds, models as mo

    def matrix(entries, groups):
        b = ds.SparseMatrixBuilder[float](rows=4, columns=3, entries=len(entries), has_custom_row_grouping=True, row_groups=3)
        b.add_next_values([r for r, _, _ in entries], [c for _, c, _ in entries], [v for _, _, v in entries], groups)
        return b.build()

    groups = [0, 2, 3]
    t = matrix([(0, 1, 0.25), (0, 2, 0.75), (1, 2, 1.0), (2, 2, 1.0), (3, 2, 1.0)], groups)
    r = matrix([(0, 1, 4.0), (0, 2, 8.0)], groups)
    labeling = mo.StateLabeling(3)
    labeling.add_label("init")
    labeling.add_label_to_state("init", 0)
    reward = mo.SparseRewardModel[float](
        optional_state_reward_vector=[1.0, 0.0, 0.0],
        optional_state_action_reward_vector=[0.0, 2.0, 0.0, 0.0],
        optional_transition_reward_matrix=r,
    )
    mdp = mo.SparseMdp[float](
        mo.SparseModelComponents[float](transition_matrix=t, state_labeling=labeling, reward_models={"c": reward})
    )
    m = lcmdp.from_stormpy(mdp)
    assert m.goal == [False, False, True] and m.choices_per_state == [2, 1, 0]
    assert m.costs() == [8.0, 3.0, 0.0]
    assert m.action_names == ["0", "1", "0"]


def test_bad_stormpy_models_are_one_line_errors():
    model = build(os.path.join(FILES, "mdp/coin2-2.nm"))
    for kwargs, words in [
        (dict(goal="done"), "goal label 'done' is not a label of the model (labels: agree, all_coins_equal_0"),
        (dict(goal="finished", costs=["time"]), "costs: 'time' is not a reward model of the model (reward models: 'steps')"),
        (dict(goal="finished", terminal="stop"), "terminal='stop' is not one of goal, keep, error"),
        (dict(goal="deadlock", terminal="keep"), "no goal state (no state is labelled 'deadlock')"),
        (dict(terminal="keep"), "goal: name the goal label (terminal='keep' leaves no other goal states)"),
    ]:
        with pytest.raises(lcmdp.Error) as e:
            lcmdp.from_stormpy(model, **kwargs)
        assert words in str(e.value) and "\n" not in str(e.value), str(e.value)
    with pytest.raises(lcmdp.Error, match="expected a stormpy sparse model"):
        lcmdp.from_stormpy("coin2-2.nm")
    ctmc = stormpy.build_model(stormpy.parse_prism_program(os.path.join(FILES, "ctmc/tiny.sm"), prism_compatibility=True))
    with pytest.raises(lcmdp.Error, match="a CTMC model; expected an MDP or a DTMC"):
        lcmdp.from_stormpy(ctmc)
    exact = stormpy.build_model[stormpy.Rational](stormpy.parse_prism_program(os.path.join(FILES, "mdp/coin2-2.nm")))
    with pytest.raises(lcmdp.Error, match="exact"):
        lcmdp.from_stormpy(exact, goal="finished")


def test_the_induced_dtmc_is_the_plans_chain():
    """The fork's optimum mixes short (0.3) and long (0.7): the chain from state 0 goes to B w.p. 0.3 and to C w.p.
    0.7 (then to D), with risk 0.3 * 1 + 0.7 * 2 = 1.7 at state 0 and 3 at C; built in stormpy, no checking."""
    a = fork_arrays()
    plan = lcmdp.plan(lcmdp.model_from_arrays(**a), **FORK_SETTINGS)
    chain = plan.induced_model()
    dtmc = plan.to_stormpy()
    assert dtmc.model_type.name == "DTMC" and dtmc.nr_states == chain.num_states == 4
    assert list(dtmc.initial_states) == [0]
    M = dtmc.transition_matrix
    rows = {s: sorted((int(e.column), round(float(e.value), 6)) for e in M.get_row(s)) for s in range(4)}
    goal = [s for s in range(4) if chain.goal[s]]
    assert all(rows[g] == [(g, 1.0)] for g in goal)
    assert sorted(p for _, p in rows[0]) == [0.3, 0.7]
    risk = dtmc.reward_models["risk"].state_action_rewards
    # (the LP's interior point mixes 0.3 and 0.7 to about 1e-10)
    assert abs(risk[0] - 1.7) <= 1e-6 and sorted(round(x, 6) for x in risk) == [0, 0, 1.7, 3]
    # The chain's numbers, not rounded: rows and rewards are those of induced_model().
    indptr, indices, data = chain.transitions()
    assert sorted(float(e.value) for e in M.get_row(0)) == sorted(data[indptr[0] : indptr[1]])
    assert risk[0] == chain.costs()[chain.cost_names.index("risk")]
    lab = dtmc.labeling
    assert sorted(lab.get_states("goal")) == goal
    accepting = sorted(lab.get_states("accepting_task"))
    assert accepting == [s for s in range(4) if "accepting_task" in chain.labels[s]] and len(accepting) == 1
    assert plan.storm_properties() == {
        "spec:task": 'P=? [F "accepting_task"]',
        "cost:risk": 'R{"risk"}=? [F "goal"]',
        "cost:length": 'R{"length"}=? [F "goal"]',
    }


def test_several_initial_states_get_one_initial_state_in_the_dtmc():
    a = fork_arrays()
    a["initial"] = np.array([0.5, 0, 0.5, 0])
    plan = lcmdp.plan(lcmdp.model_from_arrays(**a), **dict(FORK_SETTINGS, simulation={"trajectories": 0}))
    chain = plan.induced_model()
    dtmc = plan.to_stormpy()
    n = chain.num_states
    assert dtmc.nr_states == n + 1 and list(dtmc.initial_states) == [n]
    row = sorted((int(e.column), float(e.value)) for e in dtmc.transition_matrix.get_row(n))
    assert row == sorted(chain.initial)
    assert all(dtmc.reward_models[c].state_action_rewards[n] == 0 for c in chain.cost_names)


def test_a_jani_model_plans_as_its_prism_model():
    """csma2-2 converted to JANI by stormpy (`to_jani`) and built from it: the states are numbered otherwise, the
    plan's exact evaluation is the PRISM model's."""
    program = stormpy.parse_prism_program(os.path.join(FILES, "mdp/csma2-2.nm"))
    jani, _ = program.to_jani([])
    settings = dict(objective="time", specs=[("safe", "G !collision_max_backoff", 0.8, "ltl")], simulation={"trajectories": 0})
    from_jani = lcmdp.plan(lcmdp.from_stormpy(stormpy.build_model(jani), goal="all_delivered"), **settings)
    from_prism = lcmdp.plan(lcmdp.from_stormpy(stormpy.build_model(program), goal="all_delivered"), **settings)
    assert from_jani.certified and from_prism.certified
    assert from_jani.model.num_states == from_prism.model.num_states == 1038
    a, b = from_jani.evaluation, from_prism.evaluation
    assert abs(a.costs["time"] - b.costs["time"]) <= 1e-12 * b.costs["time"]
    assert abs(a.spec_probabilities["safe"] - 0.875) <= 1e-12  # P(F collision_max_backoff) = 1/8 under every policy

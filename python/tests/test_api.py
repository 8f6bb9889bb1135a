"""The Python API over the Rust session: diagnostics as exceptions, stepping and events,
stack edits through the one Stack, the runner driven by the caller's measurements."""

import pathlib

import numpy as np
import pytest

import taskseq

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPTS = ROOT / "scripts"


def test_a_script_runs_to_convergence_and_tells_its_story():
    plan = taskseq.load(SCRIPTS / "experiment_c.task")
    assert plan.tasks == ["eG", "eZ", "eAlpha", "eR"] and plan.dof == 6 and plan.dt == 0.04
    runner = plan.runner()
    seen = []
    while runner.running:
        step = runner.step()
        assert step == runner.last_events
        seen += step
    assert runner.outcome == {"outcome": "converged"}
    kinds = [(e.kind, e.task) for e in seen]
    assert kinds[:2] == [("remove", "eR"), ("remove", "eAlpha")], kinds
    assert ("pushback", "eAlpha") in kinds and ("lookahead_start", "e_art(q4)") in kinds
    assert [e.to_dict() for e in seen] == [e.to_dict() for e in runner.events]
    assert isinstance(runner.q, np.ndarray) and runner.q.shape == (6,)
    assert runner.error_norms.max() < 1e-3, "every subtask converged"
    assert np.all(runner.qd == 0.0), "a run that ended commands nothing"
    assert runner.step() == [] and not runner.running, "stepping a finished run changes nothing"


def test_the_trace_is_a_record_list_pandas_reads():
    pd = pytest.importorskip("pandas")
    runner = taskseq.load(SCRIPTS / "servo.task").runner()
    runner.run()
    df = pd.DataFrame(runner.trace())
    assert len(df) == runner.it + 1
    assert {"it", "t", "q1", "qd6", "stack", "e.eG", "in.eG", "events"} <= set(df.columns)
    assert df["e.eG"].iloc[-1] < 1e-3 < df["e.eG"].iloc[0]
    assert (df["it"].diff().dropna() == 1).all()


def test_a_script_that_does_not_check_raises_its_diagnostics():
    text = "robot generic { dof: 2 }\ntask a = joint(j: 3, target: 0)\nstack [a]\n"
    with pytest.raises(taskseq.TaskseqError) as info:
        taskseq.loads(text, name="bad.task")
    (d,) = info.value.diagnostics
    assert (d.code, d.severity, d.file, d.line, d.column) == ("E0203", "error", "bad.task", 2, 19)
    assert "joint 3 does not exist" in d.message and d.help == "joints are numbered 1 to 2"
    rendered = str(info.value)
    assert "error[E0203]" in rendered and "bad.task:2:19" in rendered and rendered.endswith("1 error")


def test_overrides_and_their_mistakes():
    plan = taskseq.load(SCRIPTS / "panda_rotation.task", sets={"turn": "10 deg"}, steps=20)
    assert plan.max_steps == 20 and plan.joints[0] == "panda_joint1"
    runner = plan.runner()
    assert runner.run() == "budget_exhausted" and runner.it == 20
    with pytest.raises(taskseq.TaskseqError) as info:
        taskseq.load(SCRIPTS / "experiment_c.task", sets={"no_such_name": 1})
    assert info.value.diagnostics[0].code.startswith("E")
    with pytest.raises(ValueError, match="one of off, monitor, enforce"):
        taskseq.load(SCRIPTS / "experiment_c.task", qp_check="sometimes")
    with pytest.raises(OSError, match="missing.task"):
        taskseq.load(SCRIPTS / "missing.task")


def test_edits_go_through_the_stack():
    runner = taskseq.load(SCRIPTS / "servo.task").runner()
    assert runner.stack == ["eG", "eAlpha", "eR", "eZ"]
    e = runner.remove("eZ")
    assert (e.kind, e.task) == ("remove", "eZ") and runner.stack == ["eG", "eAlpha", "eR"]
    runner.swap("eG", "eR")
    assert runner.stack == ["eR", "eAlpha", "eG"]
    runner.down("eR")
    assert runner.stack == ["eAlpha", "eR", "eG"]
    runner.push("eZ")  # at the lowest priority
    assert runner.stack == ["eAlpha", "eR", "eG", "eZ"]
    with pytest.raises(ValueError, match="eZ"):
        runner.push("eZ")  # already in the stack: the Stack refuses, nothing changes
    with pytest.raises(ValueError, match="no subtask `eQ`; the script declares eG"):
        runner.up("eQ")
    events = runner.step()
    assert [(e.kind, e.task) for e in events] == [("remove", "eZ"), ("swap", "eG"), ("swap", "eR"), ("push", "eZ")]
    runner.protect("eG")
    assert runner.run() == "converged"


def test_a_loop_of_the_callers_is_the_built_in_run():
    plan = taskseq.load(SCRIPTS / "experiment_c.task")
    built_in = plan.runner()
    built_in.run()
    runner, q = plan.runner(), plan.start.copy()
    while runner.running:
        runner.step(q=q)
        q = q + runner.qd * plan.dt
    assert runner.outcome == built_in.outcome and runner.it == built_in.it
    assert [e.to_dict() for e in runner.events] == [e.to_dict() for e in built_in.events]
    assert np.array_equal(q, built_in.q), "the same Euler step: bit for bit"


def test_measured_dots_drive_the_image_subtasks():
    plan = taskseq.load(SCRIPTS / "servo.task")
    assert plan.target.shape == (4, 3)
    a, b = plan.runner(), plan.runner()
    a.step(q=plan.start)  # the model's own projection
    b.step(q=plan.start, dots=np.zeros((4, 2)))  # every dot on the optical axis: a degenerate image
    assert not b.running and b.outcome["outcome"] == "failed", b.outcome
    with pytest.raises(ValueError, match="3 dots measured for a target of 4"):
        a.step(q=plan.start, dots=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="5 joint positions measured for a robot of 6 joints"):
        a.step(q=plan.start[:5])
    with pytest.raises(ValueError, match="must be finite"):
        a.step(q=np.full(6, np.nan))
    with pytest.raises(ValueError, match="without q"):
        a.step(dots=np.zeros((4, 2)))
    assert a.it == 1, "refused measurements step nothing"


def test_the_mujoco_example_agrees_with_the_built_in_run():
    pytest.importorskip("mujoco")
    import importlib.util

    spec = importlib.util.spec_from_file_location("mujoco_loop", ROOT / "examples" / "python" / "mujoco_loop.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    figures, problems = example.main()
    assert problems == []
    assert figures["events"] == 6 and figures["max_dq"] < example.Q_TOLERANCE


def test_the_readme_snippet_runs_experiment_c_to_convergence(capsys, monkeypatch):
    readme = (ROOT / "README.md").read_text()
    start = readme.index("```python\n") + len("```python\n")
    snippet = readme[start : readme.index("```", start)]
    assert len(snippet.strip().splitlines()) <= 10
    monkeypatch.chdir(ROOT)
    exec(compile(snippet, "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert "remove eR" in out and "pushback eAlpha" in out
    assert out.strip().endswith("{'outcome': 'converged'} at it 1295")

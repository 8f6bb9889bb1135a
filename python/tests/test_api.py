"""The Python API over the Rust session: diagnostics as exceptions, stepping and events,
stack edits through the one Stack, the runner driven by the caller's measurements."""

import pathlib
import pickle
import signal
import threading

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
    runner = taskseq.load(SCRIPTS / "servo.task").runner(trace=True)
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
    with pytest.raises(ValueError, match="a swap of eG with itself changes nothing"):
        runner.swap("eG", "eG")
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
    assert out.strip().endswith("{'outcome': 'converged'} at it 644")


LONG = """robot generic { dof: 2, q_min: [-10, -10], q_max: [10, 10] }
task a = joint(j: 1, target: 0.5) gain 0.001 tol 1e-300
stack [a]
run { max_steps: 10000000 }
"""


def test_ctrl_c_stops_a_long_run_between_two_iterations():
    runner = taskseq.loads(LONG).runner()
    threading.Timer(0.3, signal.raise_signal, (signal.SIGINT,)).start()
    with pytest.raises(KeyboardInterrupt):
        runner.run()
    assert runner.running and 0 < runner.it < 10_000_000
    runner.step()  # the run goes on from where it stopped


def test_a_runner_serves_any_thread_one_call_at_a_time():
    runner = taskseq.load(SCRIPTS / "servo.task").runner()
    done = []
    t = threading.Thread(target=lambda: done.append(runner.run()))
    t.start()
    t.join()
    assert done == ["converged"] and runner.outcome == {"outcome": "converged"}


def test_a_finished_run_refuses_edits_and_a_traceless_runner_its_trace():
    runner = taskseq.load(SCRIPTS / "servo.task").runner()
    runner.run()
    with pytest.raises(RuntimeError, match="the run has ended \\(converged at it"):
        runner.remove("eZ")
    assert runner.stack == ["eG", "eAlpha", "eR", "eZ"]
    with pytest.raises(RuntimeError, match="trace=True"):
        runner.trace()


def test_arrays_of_any_layout_and_clear_refusals_of_wrong_shapes():
    plan = taskseq.load(SCRIPTS / "experiment_c.task")
    trajectory = np.tile(plan.start[:, None], (1, 3))  # a column is a strided view
    a, b = plan.runner(), plan.runner()
    a.step(q=trajectory[:, 0])
    b.step(q=[float(x) for x in plan.start])  # a list
    assert np.array_equal(a.qd, b.qd)
    for q, message in [
        (plan.start[None, :], r"q: a 1-D array expected, found shape \(1, 6\)"),
        ("abc", "q: numbers expected"),
        (plan.start + 0j, "q: numbers expected, found an array of dtype complex128"),
        (np.ma.masked_array(plan.start, mask=[1, 0, 0, 0, 0, 0]), "q: a masked array"),
    ]:
        with pytest.raises((ValueError, TypeError), match=message):
            a.step(q=q)
    with pytest.raises(ValueError, match=r"dots: one \(x, y\) row per dot expected, found shape \(8,\)"):
        a.step(q=plan.start, dots=np.zeros(8))
    with pytest.raises(ValueError, match="the start puts joint 2 at NaN"):
        plan.runner(start=[0, np.nan, 0, 0, 0, 0])


def test_a_measured_state_past_a_limit_stays_as_measured():
    plan = taskseq.load(SCRIPTS / "experiment_c.task")
    q = plan.start.copy()
    q[3] = 7.0
    runner = plan.runner()
    runner.step(q=q)
    assert runner.outcome["reason"] == "joint_limit"
    assert runner.q[3] == 7.0


def test_sets_take_text_or_numbers_only():
    path = SCRIPTS / "generic_stack_change.task"
    for value in [np.float64(0.5), np.int64(2), 3, "0.5 + 0.25"]:
        assert taskseq.load(path, sets={"lambda": value}).dof > 0
    for value in [True, np.bool_(False), None, [1, 2]]:
        with pytest.raises(TypeError, match="a value is the script's text"):
            taskseq.load(path, sets={"lambda": value})
    with pytest.raises(ValueError, match="must be finite"):
        taskseq.load(path, sets={"lambda": float("nan")})


def test_diagnostics_survive_pickling():
    with pytest.raises(taskseq.TaskseqError) as info:
        taskseq.loads("robot x", name="bad.task")
    again = pickle.loads(pickle.dumps(info.value))
    assert str(again) == str(info.value)
    assert [d.code for d in again.diagnostics] == [d.code for d in info.value.diagnostics]


def test_a_fifo_is_refused_not_waited_on(tmp_path):
    import os

    fifo = tmp_path / "fifo.task"
    os.mkfifo(fifo)
    with pytest.raises(OSError, match="it is a FIFO, not a regular file"):
        taskseq.load(fifo)

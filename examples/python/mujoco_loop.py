"""A taskseq script in a MuJoCo loop: MuJoCo simulates the arm, taskseq commands it.

MuJoCo reads the project's URDF arm (scripts/robots/panda.urdf), velocity servos drive its
joints, and every control period the loop hands taskseq what MuJoCo measured — the joint
positions, and the four dots projected through the camera on MuJoCo's own flange frame —
and applies the joint velocity taskseq commands. The sequencing layers decide as in the
built-in simulation; the script is experiment C on the arm (removals by the joint limits, a
look-ahead, push-backs).

The run is compared with the built-in simulation's run of the same script: the same events
in the same order, each within EVENT_SLACK iterations, and joint trajectories within
Q_TOLERANCE rad at every iteration. The servos' lag is the only difference (the robot
model is the same URDF), so the tolerance is that of a servo of time constant 1/KV.

    python examples/python/mujoco_loop.py [SCRIPT]     # headless; exit 1 if they disagree
"""

import pathlib
import sys

import mujoco
import numpy as np

import taskseq

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "panda_rotation.task"
URDF = ROOT / "scripts" / "robots" / "panda.urdf"
KV = 400.0  # velocity servo gain (N·m·s/rad)
# Reflected rotor inertia of every joint (kg·m²), of the order of a Panda's drives. Without
# it the lightest links (≈ 1 kg, I ≈ 3e-3 kg·m²) make the servo's time constant I/KV far
# below MuJoCo's step, and the servo rings: measured, the joints then drift 5 rad apart.
ARMATURE = 0.1
TIMESTEP = 0.5e-3  # MuJoCo's step (s); a control period is dt / TIMESTEP of them
# Measured on panda_rotation.task (784 iterations): the same six events at the same
# iterations, the joints at most 1.8e-3 rad apart (3.2e-3 with half the armature).
Q_TOLERANCE = 5e-3  # rad, every joint at every iteration
EVENT_SLACK = 1  # iterations


def mujoco_arm(plan):
    """The URDF arm in MuJoCo: no gravity and no contacts (the script's constraints are the
    subject here), a velocity servo on every joint (force limits: the URDF's efforts), the
    flange kept as its own body."""
    spec = mujoco.MjSpec.from_file(str(URDF))
    spec.compiler.fusestatic = False
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    for joint in spec.joints:
        joint.armature = ARMATURE
    for name in plan.joints:
        act = spec.add_actuator(name=name + "_servo", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_velocity(kv=KV)
    model = spec.compile()
    data = mujoco.MjData(model)
    qadr = [model.jnt_qposadr[model.joint(n).id] for n in plan.joints]
    return model, data, qadr


def measured_dots(model, data, plan):
    """The dots as a camera on MuJoCo's flange sees them: normalised (X/Z, Y/Z)."""
    cam = plan.camera
    body = model.body(cam["link"]).id
    f_m_l = np.eye(4)
    f_m_l[:3, :3] = data.xmat[body].reshape(3, 3)
    f_m_l[:3, 3] = data.xpos[body]
    c_m_f = np.linalg.inv(f_m_l @ cam["offset"])
    p = plan.target @ c_m_f[:3, :3].T + c_m_f[:3, 3]
    return p[:, :2] / p[:, 2:3]


def run_in_mujoco(plan):
    model, data, qadr = mujoco_arm(plan)
    data.qpos[qadr] = plan.start
    mujoco.mj_forward(model, data)
    runner = plan.runner()
    substeps = round(plan.dt / TIMESTEP)
    qs, events = [], []
    while runner.running:
        q = data.qpos[qadr].copy()
        qs.append(q)
        events += runner.step(q=q, dots=measured_dots(model, data, plan))
        data.ctrl[:] = runner.qd
        for _ in range(substeps):
            mujoco.mj_step(model, data)
    return runner, np.array(qs), events


def run_built_in(plan):
    runner = plan.runner(trace=True)
    runner.run()
    qs = np.array([[row[f"q{j + 1}"] for j in range(plan.dof)] for row in runner.trace()])
    return runner, qs, runner.events


def compare(mj, built):
    (r_mj, q_mj, ev_mj), (r_b, q_b, ev_b) = mj, built
    problems = []
    if r_mj.outcome != r_b.outcome:
        problems.append(f"outcomes differ: {r_mj.outcome} against {r_b.outcome}")
    story = lambda ev: [(e.kind, e.task) for e in ev]  # noqa: E731
    if story(ev_mj) != story(ev_b):
        problems.append(f"stories differ:\n  mujoco   {story(ev_mj)}\n  built-in {story(ev_b)}")
    slack = max((abs(a.it - b.it) for a, b in zip(ev_mj, ev_b)), default=0)
    if slack > EVENT_SLACK:
        problems.append(f"an event {slack} iterations apart (at most {EVENT_SLACK})")
    n = min(len(q_mj), len(q_b))
    dq = float(np.abs(q_mj[:n] - q_b[:n]).max())
    if dq > Q_TOLERANCE:
        problems.append(f"joints {dq:.2e} rad apart (at most {Q_TOLERANCE:.0e})")
    return {"events": len(ev_b), "event_slack": slack, "max_dq": dq, "iterations": (len(q_mj), len(q_b))}, problems


def main(script=SCRIPT):
    plan = taskseq.load(script)
    mj, built = run_in_mujoco(plan), run_built_in(plan)
    for e in mj[2]:
        print(e)
    figures, problems = compare(mj, built)
    print(f"mujoco: {mj[0].outcome['outcome']} at it {mj[0].it}; built-in: {built[0].outcome['outcome']} at it {built[0].it}")
    print(f"{figures['events']} events, at most {figures['event_slack']} iterations apart; "
          f"joints at most {figures['max_dq']:.2e} rad apart")
    for p in problems:
        print("DISAGREE:", p)
    return figures, problems


if __name__ == "__main__":
    _, problems = main(*sys.argv[1:])
    sys.exit(1 if problems else 0)

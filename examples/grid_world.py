"""A grid world built in numpy, planned with a task and a length bound, its policy plotted with matplotlib.

    pip install ./python matplotlib
    python examples/grid_world.py            # writes examples/grid_world.png

An 8 x 8 grid: the robot starts bottom left and must reach the goal top right. Moves (N, E, S, W) slip with
probability 0.2 to one of the two perpendicular directions (a move off the grid stays put). Entering rough
ground (H, a band across the middle, open on the east side) costs 5 risk, any other cell 0.1. The task: visit the sample site B (top
left) on the way, with probability at least 0.8 (LTLf: F B), within an expected 24 moves.
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import lcmdp

ROWS, COLS, SLIP, LENGTH = 8, 8, 0.2, 24
START, GOAL = (7, 0), (0, 7)
MOVES = {"N": (-1, 0), "E": (0, 1), "S": (1, 0), "W": (0, -1)}
SIDEWAYS = {"N": "WE", "S": "EW", "E": "NS", "W": "SN"}

region = np.full((ROWS, COLS), "A")
region[3:5, 0:6] = "H"  # rough ground, open on the east side
region[0:2, 0:2] = "B"  # the sample site
region[GOAL] = "G"

state = lambda r, c: r * COLS + c  # noqa: E731
n = ROWS * COLS
goal = np.zeros(n, bool)
goal[state(*GOAL)] = True


def target(r, c, move):
    dr, dc = MOVES[move]
    rr, cc = r + dr, c + dc
    return (rr, cc) if 0 <= rr < ROWS and 0 <= cc < COLS else (r, c)


rows, risk, actions, choices = [], [], [], np.zeros(n, int)
for r in range(ROWS):
    for c in range(COLS):
        if goal[state(r, c)]:
            continue  # goal states absorb: no choice
        for move in MOVES:
            row = np.zeros(n)
            outcomes = [(move, 1 - SLIP)] + [(m, SLIP / 2) for m in SIDEWAYS[move]]
            expected_risk = 0.0
            for m, p in outcomes:
                t = target(r, c, m)
                row[state(*t)] += p
                expected_risk += p * (5.0 if region[t] == "H" else 0.1)
            rows.append(row)
            risk.append(expected_risk)
            actions.append(move)
            choices[state(r, c)] += 1

model = lcmdp.model_from_arrays(
    choices_per_state=choices,
    transitions=np.array(rows),  # dense is fine at this size; a scipy.sparse CSR matrix for large models
    costs={"risk": risk, "length": np.ones(len(rows))},
    labels=[[region[divmod(s, COLS)]] for s in range(n)],
    initial=state(*START),
    goal=goal,
    action_names=actions,
)
plan = lcmdp.plan(
    model,
    objective="risk",
    specs=[("sample", "F B", 0.8, "ltl")],
    bounds={"length": LENGTH},
    simulation={"trajectories": 2000, "seed": 1},
)
print(plan)
print("costs:", plan.costs, "Pr(sample):", plan.spec_probabilities["sample"])
print("duals:", plan.duals)
if not plan.is_optimal:
    sys.exit(1)

# The policy: the most likely move of each cell, for each memory value (before and after visiting B).
pol = plan.policy
dfa = plan.policy_file()["specs"][0]
memories = sorted(set(pol.memory[:, 0].tolist()))

# A few simulated trajectories, from the controller in a Python loop: each cell with the memory it was in.
controller = plan.controller(seed=3)
paths = []
for _ in range(8):
    s = controller.start()
    path = [(divmod(s, COLS), controller.memory[0])]
    while controller.act() is not None:
        s = controller.step()
        path.append((divmod(s, COLS), controller.memory[0]))
    paths.append((path, controller.accepting[0][1]))

colors = {"A": "#f2f2ea", "H": "#c9a27e", "B": "#8fc98f", "G": "#8fb3d9"}
rgb = np.array([[matplotlib.colors.to_rgb(colors[x]) for x in line] for line in region])
fig, axes = plt.subplots(1, len(memories), figsize=(5.2 * len(memories), 5.6))
axes = np.atleast_1d(axes)
for ax, q in zip(axes, memories):
    ax.imshow(rgb, origin="upper")
    for (r, c), x in np.ndenumerate(region):
        if x != "A":
            ax.text(c - 0.42, r - 0.3, x, fontsize=8, color="#555555")
    here = pol.memory[:, 0] == q
    for s in sorted(set(pol.state[here].tolist())):
        rows_s = here & (pol.state == s)
        k = np.argmax(pol.probability[rows_s])
        move, p = pol.action[rows_s][k], pol.probability[rows_s][k]
        r, c = divmod(s, COLS)
        dr, dc = MOVES[move]
        fallback = pol.fallback[rows_s][k]
        ax.arrow(c - 0.3 * dc, r - 0.3 * dr, 0.45 * dc, 0.45 * dr, head_width=0.18, head_length=0.15,
                 length_includes_head=True, color="#bbbbbb" if fallback else plt.cm.viridis_r(p))
        if p < 0.999:  # a randomized state: say how the plan mixes its moves
            mix = ", ".join(f"{a} {x:.2f}" for a, x in zip(pol.action[rows_s], pol.probability[rows_s]))
            ax.add_patch(plt.Circle((c, r), 0.42, fill=False, color="#d4a017", lw=2))
            ax.text(c, r + 0.62, mix, ha="center", va="top", fontsize=7, color="#7a5c00")
    for i, (path, ok) in enumerate(paths):
        jitter = (i - len(paths) / 2) * 0.03  # keeps overlapping paths apart
        for ((r0, c0), m0), ((r1, c1), _) in zip(path, path[1:]):
            if m0 == q:  # the moves made with this memory
                ax.plot([c0 + jitter, c1 + jitter], [r0 + jitter, r1 + jitter], lw=1.2, alpha=0.7,
                        color="#2a6f2a" if ok else "#b03030")
    ax.plot(START[1], START[0], "ko")
    ax.set_title(f"memory {q}: {'B visited' if dfa['accepting'][q] else 'B not yet visited'}")
    ax.set_xticks(range(COLS))
    ax.set_yticks(range(ROWS))
sm = plt.cm.ScalarMappable(cmap="viridis_r", norm=plt.Normalize(0, 1))
fig.colorbar(sm, ax=axes, orientation="horizontal", fraction=0.05, pad=0.08,
             label="probability of the most likely move (grey: fallback, never reached)")
fig.suptitle(f"risk {plan.objective:.3f}, length {plan.costs['length']:.2f} <= {LENGTH}, "
             f"Pr(F B) {plan.spec_probabilities['sample']:.3f} >= 0.8; "
             "paths: green met the task, red did not")
out = Path(__file__).with_suffix(".png")
fig.savefig(out, dpi=110, bbox_inches="tight")
print("figure:", out)

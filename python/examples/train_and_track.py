"""Train on collected data and track the paper's circle, from Python.

Run after `pip install ./python` (or `maturin develop` in python/):

    python python/examples/train_and_track.py
"""

# %% Collect the paper's protocol on the virtual robot (fewer samples for speed).
import numpy as np

import tendon_ik

data = tendon_ik.collect(samples=5000, seed=1)
X = np.column_stack([data[c] for c in ("x_mm", "y_mm", "z_mm")])  # measured tip
y = np.column_stack([data[c] for c in ("right", "left")])  # servo commands
print(f"collected {len(X)} rows; tip x {X[:, 0].min():.1f} to {X[:, 0].max():.1f} mm")

# %% Fit each learner as `tendon-ik train` does (the hyperparameter selected
# on a validation split when not given), and read its held-out scores.
models = {
    "KNN": tendon_ik.KNN(k=2),
    "GMR": tendon_ik.GMR(components=9),
    "ELM": tendon_ik.ELM(hidden=45),
}
for name, est in models.items():
    est.fit(X, y)
    acc = {c: round(m["accuracy_pct"], 2) for c, m in est.test_scores_["metrics"].items()}
    print(f"{name}: R2 on all rows {est.score(X, y):.4f}, held-out accuracy {acc}")

# %% Uncertainty and familiarity: GMR's standard deviation, and novelty.
far = np.array([[45.0, 10.0, -5.0], [200.0, 0.0, 0.0]])
pred, std = models["GMR"].predict(far, return_std=True)
print("GMR at a familiar and a far target:", pred.round(2).tolist(), "std", std.round(2).tolist())
print("KNN novelty (distance in scaled units):", models["KNN"].novelty(far).round(3).tolist())

# %% The model file is the CLI's: `tendon-ik track --model knn.json` reads it.
models["KNN"].save("knn.json")
again = tendon_ik.load("knn.json")
assert (again.predict(X[:10]) == models["KNN"].predict(X[:10])).all()

# %% Track the circle with each model and with the constant-curvature baseline.
for name, est in [("CC-IK", None), *models.items()]:
    r = tendon_ik.track(est, "circle", laps=1)
    print(f"{name:>6}: tracking RMSE {r['tracking_rmse_mm']:.3f} mm measured, {r['tracking_rmse_true_mm']:.3f} mm true")

# %% Step the robot yourself.
robot = tendon_ik.VirtualRobot(seed=0)
for _ in range(50):
    measured, true = robot.step(30.0, 0.0, 20.0, 0.0325)
print("tip after 50 steps of right = 30 deg:", np.round(true, 2))

# %% Hysteresis: a model with history, trained on data that turns both ways.
# The static KNN above learned one branch of each loop; the clockwise circle
# shows it. `history` is `train --history`; `t_s` orders the rows.
both = tendon_ik.collect(protocol="bidirectional", samples=20_000, seed=2)
Xb = np.column_stack([both[c] for c in ("x_mm", "y_mm", "z_mm")])
yb = np.column_stack([both[c] for c in ("right", "left")])
hist = tendon_ik.KNN(k=16, history="direction,lag=5,weight=0.5").fit(Xb, yb, t_s=both["t_s"])
print("history model's query:", hist.query_columns_)
for name, est in [("static KNN", models["KNN"]), ("KNN with history", hist)]:
    cw = tendon_ik.track(est, "circle-cw", laps=1)["tracking_rmse_true_mm"]
    print(f"{name:>17}: clockwise circle {cw:.2f} mm true")
# Commands for a planned path, each fed back as the next one's history (as
# `tendon-ik predict` runs a file).
path = np.column_stack([np.full(50, 45.0), 20 * np.sin(np.linspace(0, np.pi, 50)), np.zeros(50)])
print("first commands along the path:", hist.predict_path(path)[:3].round(2).tolist())

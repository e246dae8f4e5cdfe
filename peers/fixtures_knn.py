"""Write the KNN regression fixtures that tests/knn_sklearn.rs compares against.

Run from the repository root with the pinned peers (peers/requirements.txt):
    peers/.venv/bin/python peers/fixtures_knn.py

Writes tests/fixtures/knn/:
  train.csv                 x0,x1,x2,y0,y1  (training rows, 3 -> 2)
  queries.csv               x0,x1,x2        (random queries, exact training rows, duplicates)
  pred_distance_k{1,2,5}.csv and pred_uniform_k3.csv
                            query,y0,y1     (sklearn KNeighborsRegressor predictions)

A query whose k-th and (k+1)-th nearest training inputs are equally far has no
unique neighbour set; sklearn may keep either, so such (query, k) pairs are left
out of that prediction file (the `query` column gives the row in queries.csv).
"""

import os

import numpy as np
import sklearn
from sklearn.neighbors import KNeighborsRegressor

OUT = os.path.join(os.path.dirname(__file__), "..", "tests", "fixtures", "knn")
rng = np.random.default_rng(20161208)

n = 300
x = rng.uniform(-1.0, 1.0, size=(n, 3))
# Duplicated inputs with different outputs, as hysteresis produces: the same tip
# reached with different commands.
x[10] = x[11]
x[12] = x[11]
x[40] = x[41]
y = np.column_stack(
    [
        np.sin(2.0 * x[:, 0]) + 0.5 * x[:, 1] * x[:, 2],
        np.cos(1.5 * x[:, 1]) - x[:, 0] ** 2 + 0.1 * x[:, 2],
    ]
)
y += rng.normal(0.0, 0.05, size=y.shape)

queries = np.vstack(
    [
        rng.uniform(-1.1, 1.1, size=(60, 3)),
        x[[0, 5, 11, 41, 100]],  # exact matches, two of them duplicated rows
        x[[7]] + 1e-9,  # a near-exact match
    ]
)

os.makedirs(OUT, exist_ok=True)
fmt = "%.17g"
np.savetxt(os.path.join(OUT, "train.csv"), np.hstack([x, y]), delimiter=",",
           header="x0,x1,x2,y0,y1", comments="", fmt=fmt)
np.savetxt(os.path.join(OUT, "queries.csv"), queries, delimiter=",",
           header="x0,x1,x2", comments="", fmt=fmt)

dist_all = np.sqrt(((queries[:, None, :] - x[None, :, :]) ** 2).sum(axis=2))
dist_sorted = np.sort(dist_all, axis=1)

for weights, k in [("distance", 1), ("distance", 2), ("distance", 5), ("uniform", 3)]:
    model = KNeighborsRegressor(n_neighbors=k, weights=weights, algorithm="kd_tree")
    model.fit(x, y)
    pred = model.predict(queries)
    unique = dist_sorted[:, k - 1] != dist_sorted[:, k]
    rows = np.flatnonzero(unique)
    np.savetxt(os.path.join(OUT, f"pred_{weights}_k{k}.csv"),
               np.column_stack([rows, pred[rows]]), delimiter=",",
               header="query,y0,y1", comments="", fmt=["%d", fmt, fmt])
    print(f"{weights} k={k}: {len(rows)} of {len(queries)} queries")

print(f"scikit-learn {sklearn.__version__}, numpy {np.__version__}")

"""Writes the GMR fixtures the Rust tests read (tests/fixtures/gmr/*.json).

Run with the pinned peers (peers/requirements.txt):
    peers/.venv/bin/python peers/fixtures_gmr.py

The data are a smooth, noisy toy "tendon" map: two commands in [-1, 1] bend a
unit-length tip, the tip (3 numbers) is the input and the commands (2) are the
output, as in the paper's inverse kinematics. scikit-learn's GaussianMixture
fits the joint [tip, command] rows with its defaults; gmr conditions that exact
mixture on the tip, so the Rust side can be compared on identical parameters.
"""

import json
import pathlib

import gmr
import numpy as np
import sklearn
from sklearn.mixture import GaussianMixture

OUT = pathlib.Path(__file__).resolve().parent.parent / "tests" / "fixtures" / "gmr"
SEED = 20161
N_ROWS = 400
N_INPUTS = 3


def toy_tendon_map(rng, n):
    commands = rng.uniform(-1.0, 1.0, size=(n, 2))
    a, b = 0.9 * commands[:, 0], 0.9 * commands[:, 1]
    tip = np.column_stack(
        [np.cos(a) * np.cos(b), np.sin(a) + 0.1 * b**2, np.sin(b) + 0.1 * a * b]
    )
    tip += rng.normal(scale=0.01, size=tip.shape)
    return np.hstack([tip, commands])


def main():
    rng = np.random.default_rng(SEED)
    joint = toy_tendon_map(rng, N_ROWS)
    inputs = list(range(N_INPUTS))
    # In-distribution queries plus a few well outside the training tips.
    queries = np.vstack(
        [toy_tendon_map(rng, 20)[:, :N_INPUTS], [[1.5, 0.0, 0.0], [0.0, 1.2, -1.2], [0.5, -2.0, 0.3]]]
    )

    fits = []
    for k in (1, 3, 6):
        gm = GaussianMixture(n_components=k, covariance_type="full", random_state=SEED).fit(joint)
        model = gmr.GMM(
            n_components=k, priors=gm.weights_, means=gm.means_, covariances=gm.covariances_
        )
        cond_cov = [model.condition(inputs, q).to_mvn().covariance.tolist() for q in queries]
        marginal = gmr.GMM(
            n_components=k,
            priors=gm.weights_,
            means=gm.means_[:, inputs],
            covariances=gm.covariances_[:, inputs][:, :, inputs],
        )
        fits.append(
            {
                "n_components": k,
                "weights": gm.weights_.tolist(),
                "means": gm.means_.tolist(),
                "covariances": gm.covariances_.tolist(),
                "sklearn_score": float(gm.score(joint)),
                "sklearn_bic": float(gm.bic(joint)),
                "sklearn_aic": float(gm.aic(joint)),
                "sklearn_n_iter": int(gm.n_iter_),
                "gmr_predict": model.predict(inputs, queries).tolist(),
                "gmr_conditional_covariance": cond_cov,
                "gmr_input_log_density": np.log(marginal.to_probability_density(queries)).tolist(),
            }
        )

    fixture = {
        "generator": "peers/fixtures_gmr.py",
        "versions": {"numpy": np.__version__, "sklearn": sklearn.__version__, "gmr": gmr.__version__},
        "seed": SEED,
        "n_inputs": N_INPUTS,
        "joint": joint.tolist(),
        "queries": queries.tolist(),
        "fits": fits,
    }
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "toy_tendon.json").write_text(json.dumps(fixture) + "\n")
    print(f"wrote {OUT / 'toy_tendon.json'}")
    for f in fits:
        print(f["n_components"], f["sklearn_score"], f["sklearn_n_iter"], f["gmr_input_log_density"][-3:])


if __name__ == "__main__":
    main()

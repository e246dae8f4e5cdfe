"""scikit-learn's own estimator checks, on every learner.

The checks run with the hyperparameter given (k=2, components=2, hidden=20):
with None the estimator selects it on a validation split of the training rows,
as `tendon-ik train` does, and several checks fit on 10 rows, too few to
sweep k up to 10 or 15 components. `dedup=True` (the CLI's `--dedup`) because
some checks fit on small integer-valued random data with repeated rows, which
the CLI, and so the estimators by default, refuse.

Checks expected to fail: none.
Skipped by scikit-learn itself (6): the pandas checks (pandas is not installed
in the test environment) and the array-API checks (SCIPY_ARRAY_API unset).
"""

from sklearn.utils.estimator_checks import parametrize_with_checks

from tendon_ik import ELM, GMR, KNN, LWR

ESTIMATORS = [KNN(k=2, dedup=True), GMR(components=2, dedup=True), ELM(hidden=20, dedup=True), LWR(k=4, dedup=True)]
EXPECTED_FAILED: dict = {}


@parametrize_with_checks(ESTIMATORS, expected_failed_checks=lambda est: EXPECTED_FAILED.get(type(est).__name__, {}))
def test_sklearn_compatible_estimator(estimator, check):
    check(estimator)

"""The package's estimators are scikit-learn estimators: checks, clone, model selection, calibration.

:func:`sklearn.utils.estimator_checks.check_estimator` feeds random data of its own
making. The checks declared below as expected to fail are those whose data cannot be
an input of the estimator (X with other than the 5 axes of the space, values outside
its limits, labels other than success/failure, a target that is not the estimator's
target); each is asserted to fail, so that the declared list stays no longer than it
must be.
"""

from __future__ import annotations

import pickle

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone, is_classifier
from sklearn.calibration import CalibrationDisplay
from sklearn.model_selection import GridSearchCV, StratifiedKFold, cross_val_score, train_test_split
from sklearn.utils import get_tags
from sklearn.utils.estimator_checks import check_estimator

from attainment_lite.runs.datasets import load_dataset
from attainment_lite.features.readout import LatentReadout
from attainment_lite.mapping.maps import LinearFeatureMap
from attainment_lite.regions.performance_model import PerformanceModel
from attainment_lite.space import AXES


def _columns(k: int) -> str:
    return f"feeds X with {k} column(s); the model is defined on exactly the 5 axes of X"


PERFORMANCE_MODEL_FAILS = {
    "check_fit_score_takes_y": _columns(3),
    "check_estimators_overwrite_params": _columns(2),
    "check_dont_overwrite_parameters": _columns(3),
    "check_estimators_fit_returns_self": _columns(2),
    "check_readonly_memmap_input": _columns(2),
    "check_n_features_in_after_fitting": _columns(4),
    "check_positive_only_tag_during_fit": _columns(4) + " (iris)",
    "check_estimators_dtypes": "X's 5 columns are uniform on [0, 3], outside the limits of ice, ki and kd; y is 1/2",
    "check_dtype_object": _columns(10),
    "check_estimators_empty_data_messages": "wants sklearn's '0 feature(s)' wording; the model names its 5 columns",
    "check_pipeline_consistency": _columns(3),
    "check_estimators_nan_inf": _columns(3) + " (NaN and inf are refused on 5 columns: test_regions)",
    "check_estimators_pickle": _columns(3),
    "check_f_contiguous_array_estimator": _columns(3),
    "check_classifier_data_not_an_array": _columns(2),
    "check_classifiers_one_label": _columns(3) + " (one class is refused on 5 columns: test_regions)",
    "check_classifiers_classes": _columns(2) + "; and y is string labels, not success/failure",
    "check_classifiers_train": _columns(2),
    "check_classifiers_regression_target": _columns(10) + " (a continuous y is refused as not 0/1)",
    "check_supervised_y_2d": _columns(3),
    "check_classifier_not_supporting_multiclass": _columns(20) + " (y other than 0/1 is refused)",
    "check_methods_sample_order_invariance": _columns(3),
    "check_methods_subset_invariance": _columns(3),
    "check_fit2d_1sample": _columns(10),
    "check_fit2d_1feature": _columns(1),
    "check_dict_unchanged": _columns(3),
    "check_fit_idempotent": _columns(2),
    "check_fit_check_is_fitted": _columns(2),
    "check_n_features_in": _columns(2),
    "check_fit2d_predict1d": _columns(3),
}


def _one_d_target(k: int) -> str:
    return f"fits {k} latent column(s) to a 1-d target; the map needs one physical column per latent column"


LINEAR_MAP_FAILS = {
    "check_fit_score_takes_y": _one_d_target(3),
    "check_estimators_overwrite_params": _one_d_target(2),
    "check_dont_overwrite_parameters": _one_d_target(3),
    "check_estimators_fit_returns_self": _one_d_target(2),
    "check_readonly_memmap_input": _one_d_target(2),
    "check_n_features_in_after_fitting": _one_d_target(4),
    "check_positive_only_tag_during_fit": _one_d_target(4) + " (iris)",
    "check_estimators_dtypes": _one_d_target(5),
    "check_dtype_object": _one_d_target(10),
    "check_pipeline_consistency": _one_d_target(3),
    "check_estimators_nan_inf": _one_d_target(3),
    "check_estimators_pickle": _one_d_target(3),
    "check_f_contiguous_array_estimator": _one_d_target(3),
    "check_transformer_data_not_an_array": _one_d_target(3),
    "check_transformer_general": _one_d_target(3),
    "check_transformer_preserve_dtypes": _one_d_target(3),
    "check_methods_sample_order_invariance": _one_d_target(3),
    "check_methods_subset_invariance": _one_d_target(3),
    "check_fit2d_1sample": _one_d_target(10),
    "check_dict_unchanged": _one_d_target(3),
    "check_fit_idempotent": _one_d_target(2),
    "check_fit_check_is_fitted": _one_d_target(2),
    "check_n_features_in": _one_d_target(2),
    "check_fit2d_predict1d": _one_d_target(3),
}

_NOT_FACTORS = "y is an array; the read-out is fitted on a factors table with columns ice (0/1) and angle_deg"
READOUT_FAILS = {
    "check_fit_score_takes_y": _NOT_FACTORS,
    "check_estimators_overwrite_params": _NOT_FACTORS,
    "check_dont_overwrite_parameters": _NOT_FACTORS,
    "check_estimators_fit_returns_self": _NOT_FACTORS,
    "check_readonly_memmap_input": _NOT_FACTORS,
    "check_n_features_in_after_fitting": _NOT_FACTORS,
    "check_positive_only_tag_during_fit": _NOT_FACTORS,
    "check_estimators_dtypes": _NOT_FACTORS,
    "check_dtype_object": _NOT_FACTORS,
    "check_estimators_empty_data_messages": "z has 0 columns: the read-out names the missing latent index",
    "check_pipeline_consistency": _NOT_FACTORS,
    "check_estimators_nan_inf": _NOT_FACTORS,
    "check_estimators_pickle": _NOT_FACTORS,
    "check_f_contiguous_array_estimator": _NOT_FACTORS,
    "check_transformer_data_not_an_array": _NOT_FACTORS,
    "check_transformer_general": _NOT_FACTORS,
    "check_transformer_preserve_dtypes": _NOT_FACTORS,
    "check_methods_sample_order_invariance": _NOT_FACTORS,
    "check_methods_subset_invariance": _NOT_FACTORS,
    "check_fit2d_1sample": _NOT_FACTORS,
    "check_fit2d_1feature": "z has 1 column; this read-out reads latents 0 and 1",
    "check_dict_unchanged": _NOT_FACTORS,
    "check_fit_idempotent": _NOT_FACTORS,
    "check_fit_check_is_fitted": _NOT_FACTORS,
    "check_n_features_in": _NOT_FACTORS,
    "check_fit2d_predict1d": _NOT_FACTORS,
}


@pytest.fixture(scope="module")
def sweep400():
    d = load_dataset("sweep400")
    return d[list(AXES)], d["success"]


@pytest.mark.parametrize(
    "estimator, declared",
    [(PerformanceModel(), PERFORMANCE_MODEL_FAILS), (LinearFeatureMap(), LINEAR_MAP_FAILS),
     (LatentReadout(0, 1), READOUT_FAILS)],
    ids=["PerformanceModel", "LinearFeatureMap", "LatentReadout"],
)
def test_check_estimator_passes_but_for_the_declared_checks_each_of_which_fails(estimator, declared):
    results = check_estimator(estimator, expected_failed_checks=declared, on_skip=None)  # raises on any other
    xfailed = {r["check_name"] for r in results if r["status"] == "xfail"}
    assert xfailed == set(declared), f"declared but passing: {sorted(set(declared) - xfailed)}"
    passed = {r["check_name"] for r in results if r["status"] == "passed"}
    assert {"check_estimators_unfitted", "check_requires_y_none", "check_complex_data",
            "check_estimator_sparse_array", "check_estimator_sparse_matrix"} <= passed


def test_on_valid_trials_fits_are_idempotent_and_predictions_survive_subsets_order_and_pickling(sweep400):
    # What the declared checks would test, on inputs the model accepts.
    X, y = sweep400
    X_fit, y_fit, X_new = X.iloc[:80], y.iloc[:80], X.iloc[80:120].to_numpy()
    X_before = X_new.copy()
    model = PerformanceModel().fit(X_fit, y_fit)
    state = dict(vars(model))
    p = model.predict_proba(X_new)
    assert vars(model).keys() == state.keys() and all(vars(model)[k] is v for k, v in state.items())
    np.testing.assert_array_equal(X_new, X_before)
    np.testing.assert_array_equal(PerformanceModel().fit(X_fit, y_fit).predict_proba(X_new), p)
    np.testing.assert_allclose(model.predict_proba(X_new[::-1]), p[::-1], rtol=1e-12)
    np.testing.assert_allclose(np.vstack([model.predict_proba(X_new[i:i + 1]) for i in range(len(X_new))]), p,
                               rtol=1e-10)
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(model)).predict_proba(X_new), p)
    assert model.n_features_in_ == 5
    with pytest.raises(ValueError, match="shape"):
        model.predict(X_new[:, :4])


def test_fitted_map_and_read_out_pickle_and_refuse_another_number_of_columns():
    rng = np.random.default_rng(0)
    z = rng.normal(size=(40, 3))
    factors = pd.DataFrame({"ice": (z[:, 0] > 0).astype(int), "angle_deg": 15 + 5 * z[:, 1].clip(-3, 3)})
    for est, fit_args, new in ((LinearFeatureMap(), (z, 2 * z + 1), z[:5]), (LatentReadout(0, 1), (z, factors), z[:5])):
        est.fit(*fit_args)
        np.testing.assert_array_equal(np.asarray(pickle.loads(pickle.dumps(est)).transform(new)),
                                      np.asarray(est.transform(new)))
        assert est.n_features_in_ == 3
        with pytest.raises(ValueError, match="fitted on 3"):
            est.transform(np.hstack([new, new]))


def test_tags_say_binary_classifier_of_nonnegative_X_and_transformers_that_need_y():
    tags = get_tags(PerformanceModel())
    assert is_classifier(PerformanceModel()) and tags.target_tags.required
    assert not tags.classifier_tags.multi_class and tags.input_tags.positive_only
    assert not tags.input_tags.allow_nan and not tags.input_tags.sparse
    assert get_tags(LinearFeatureMap()).target_tags.required and get_tags(LatentReadout(0, 1)).target_tags.required


def test_clone_copies_parameters_and_leaves_the_fitted_state_behind(sweep400):
    X, y = sweep400
    model = PerformanceModel("bernoulli", n_iter=20, seed=3).fit(X.iloc[:60], y.iloc[:60])
    copy = clone(model)
    assert copy.get_params() == model.get_params() and copy is not model
    assert not any(k.endswith("_") for k in vars(copy))
    for est in (LinearFeatureMap(["ice"]), LatentReadout(2, 5, angle_method="linear")):
        assert clone(est).get_params() == est.get_params()


def test_cross_validated_neg_log_loss_on_sweep400_is_finite_and_beats_the_base_rate(sweep400):
    X, y = sweep400
    scores = cross_val_score(PerformanceModel(), X, y, cv=3, scoring="neg_log_loss")
    base = -(y.mean() * np.log(y.mean()) + (1 - y.mean()) * np.log(1 - y.mean()))  # ≈ 0.69 nats
    assert scores.shape == (3,) and np.isfinite(scores).all()
    assert (-scores < base - 0.3).all(), scores  # measured ≈ 0.09 nats a fold


def test_predict_proba_columns_follow_classes_for_bool_and_01_outcomes(sweep400):
    X, y = sweep400
    for target in (y, y.astype(int)):
        model = PerformanceModel().fit(X.iloc[:100], target.iloc[:100])
        proba = model.predict_proba(X.iloc[100:150])
        assert list(model.classes_) == [False, True] and proba.shape == (50, 2)
        np.testing.assert_array_equal(model.predict(X.iloc[100:150]), model.classes_[proba.argmax(1)])


def test_grid_search_over_n_iter_refits_the_best_on_all_trials(sweep400):
    X, y = sweep400
    folds = StratifiedKFold(3, shuffle=True, random_state=0)
    search = GridSearchCV(PerformanceModel(), {"n_iter": [3, 50]}, cv=folds, scoring="neg_log_loss").fit(X, y)
    assert search.best_params_["n_iter"] in (3, 50)
    assert np.isfinite(search.cv_results_["mean_test_score"]).all()
    assert search.best_estimator_.method_ == "laplace" and search.predict_proba(X).shape == (len(X), 2)


def test_calibration_display_from_estimator_bins_held_out_trials(sweep400):
    import matplotlib.pyplot as plt

    X, y = sweep400
    X_train, X_test, y_train, y_test = train_test_split(X, y, test_size=0.5, stratify=y, random_state=0)
    model = PerformanceModel().fit(X_train, y_train)
    display = CalibrationDisplay.from_estimator(model, X_test, y_test, n_bins=5)
    assert ((display.prob_pred >= 0) & (display.prob_pred <= 1)).all()
    assert ((display.prob_true >= 0) & (display.prob_true <= 1)).all()
    np.testing.assert_allclose(display.y_prob, model.predict_success(X_test))
    plt.close(display.figure_)

"""Tests of the GP performance model and its attainment-region readings."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import sparse, special

from attainment_lite import metrics
from attainment_lite.regions import performance_model
from attainment_lite.runs.datasets import load_dataset
from attainment_lite.regions.performance_model import PerformanceModel
from attainment_lite.space import AXES

# Fixed-seed nats margin: the 400-trial model must beat the base rate by this much on
# 2048 held-out trials (measured gap ≈ 0.6 nats; 0.1 leaves room for any seed).
LOGLOSS_MARGIN = 0.1
# Shuffled labels: no model may beat the constant predictor by more than this.
SHUFFLED_TOLERANCE = 0.02


@pytest.fixture(scope="module")
def sweep400():
    return load_dataset("sweep400")


@pytest.fixture(scope="module")
def sweep2000():
    return load_dataset("sweep2000")


@pytest.fixture(scope="module")
def bernoulli400(sweep400):
    return PerformanceModel(seed=0).fit(sweep400[list(AXES)], sweep400["success"])


@pytest.fixture(scope="module")
def gaussian100(sweep400):
    d = sweep400.iloc[:120]
    return PerformanceModel("gaussian", n_iter=40).fit(d[list(AXES)], d["success"])


def _grid(n=200, seed=3):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.integers(0, 2, n), rng.uniform(0, 30, n), rng.uniform(0, 2, n),
                            rng.uniform(0, 0.05, n), rng.uniform(0, 0.01, n)]).astype(float)


def _object_array(X, where=None, value=None):
    """X as a numpy array of dtype object (as a mixed-dtype table's ``to_numpy()`` gives), one cell set."""
    arr = X.to_numpy().astype(object)
    if where is not None:
        arr[where] = value
    return arr


def _constant_log_loss(y_train, y_test):
    return metrics.log_loss(y_test, np.full(len(y_test), np.mean(y_train)))


def test_fit_returns_self_and_sets_learned_attributes(sweep400):
    d = sweep400.iloc[:150]
    model = PerformanceModel()
    assert model.fit(d[list(AXES)], d["success"]) is model
    assert list(model.classes_) == [False, True]
    assert model.n_features_in_ == 5
    assert list(model.feature_names_in_) == list(AXES)
    assert set(model.lengthscales_) == set(AXES)
    assert all(v > 0 for v in model.lengthscales_.values())
    assert model.fit_time_s_ > 0 and model.method_ == "laplace"


def test_init_only_stores_arguments():
    model = PerformanceModel("gaussian", n_iter=7, seed=3)
    assert (model.likelihood, model.n_iter, model.seed) == ("gaussian", 7, 3)
    assert not any(k.endswith("_") for k in vars(model))


def test_predict_proba_rows_sum_to_one_in_unit_interval(bernoulli400, gaussian100):
    X = _grid()
    for model in (bernoulli400, gaussian100):
        proba = model.predict_proba(X)
        assert proba.shape == (len(X), 2)
        assert np.all((proba >= 0) & (proba <= 1))
        np.testing.assert_allclose(proba.sum(1), 1.0, atol=1e-12)
        np.testing.assert_array_equal(proba[:, 1], model.predict_success(X))


def test_fit_is_deterministic_for_a_seed(sweep2000):
    d = sweep2000.iloc[:300]
    X, y = d[list(AXES)], d["success"]
    for kw in ({}, {"n_inducing": 32, "batch_size": 64, "n_iter": 30}):
        p1 = PerformanceModel(seed=5, **kw).fit(X, y).predict_success(_grid())
        p2 = PerformanceModel(seed=5, **kw).fit(X, y).predict_success(_grid())
        np.testing.assert_array_equal(p1, p2)


def test_fit_leaves_global_torch_random_state_alone(sweep2000):
    import torch

    d = sweep2000.iloc[:200]
    state = torch.random.get_rng_state().clone()
    PerformanceModel(n_inducing=16, batch_size=64, n_iter=5).fit(d[list(AXES)], d["success"])
    assert torch.equal(state, torch.random.get_rng_state())


def test_gaussian_predictions_are_clipped_to_unit_interval(gaussian100):
    X = _grid(2000)
    mu, _ = gaussian100.latent(X)
    p = gaussian100.predict_success(X)
    assert (mu < 0).any() or (mu > 1).any(), "grid should reach the GP mean outside [0, 1]"
    np.testing.assert_array_equal(p, np.clip(mu, 0, 1))


def test_prob_above_matches_closed_form_and_falls_with_eta(bernoulli400, gaussian100):
    X = _grid()
    etas = [0.2, 0.5, 0.8, 0.95]
    mu, var = bernoulli400.latent(X)
    for eta in etas:
        expected = special.ndtr((mu - special.ndtri(eta)) / np.sqrt(var))
        np.testing.assert_allclose(bernoulli400.prob_above(X, eta), expected, rtol=1e-12)
    mu_g, var_g = gaussian100.latent(X)
    np.testing.assert_allclose(gaussian100.prob_above(X, 0.8), special.ndtr((mu_g - 0.8) / np.sqrt(var_g)),
                               rtol=1e-12)
    for model in (bernoulli400, gaussian100):
        probs = np.array([model.prob_above(X, eta) for eta in etas])
        assert np.all(np.diff(probs, axis=0) <= 1e-15)


def test_prob_above_agrees_with_monte_carlo_over_the_latent(bernoulli400):
    # P[Φ(f) > η] by sampling f ~ N(μ, σ²): 20 000 draws, tolerance 5 standard errors.
    X = _grid(20)
    mu, var = bernoulli400.latent(X)
    f = np.random.default_rng(0).normal(mu, np.sqrt(var), size=(20000, len(mu)))
    mc = (special.ndtr(f) > 0.8).mean(0)
    assert np.all(np.abs(mc - bernoulli400.prob_above(X, 0.8)) <= 5 * 0.5 / np.sqrt(20000))


def test_region_readings_nest(bernoulli400, gaussian100):
    # Bernoulli: p̂ ≥ η ⇔ μ ≥ Φ⁻¹(η)√(1+σ²), and P[Φ(f) > η] ≥ ½ ⇔ μ ≥ Φ⁻¹(η); so for η > ½ the
    # mean region lies inside the probabilistic region at confidence ½, and the latter shrinks
    # as the confidence grows. Gaussian: both readings at confidence ½ are μ ≥ η exactly.
    X = _grid(3000)
    mean = bernoulli400.in_region(X, 0.8, "mean")
    half = bernoulli400.in_region(X, 0.8, "probabilistic", confidence=0.5)
    strict = bernoulli400.in_region(X, 0.8, "probabilistic", confidence=0.95)
    assert mean.any() and not mean.all()
    assert np.all(half[mean]) and np.all(half[strict]) and strict.sum() <= mean.sum() <= half.sum()
    low_mean = bernoulli400.in_region(X, 0.3, "mean")
    low_half = bernoulli400.in_region(X, 0.3, "probabilistic", confidence=0.5)
    assert np.all(low_mean[low_half])
    np.testing.assert_array_equal(gaussian100.in_region(X, 0.8, "mean"),
                                  gaussian100.in_region(X, 0.8, "probabilistic", confidence=0.5))


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda X, y: (X, np.ones(len(y), bool)), "one class"),
        (lambda X, y: (X.assign(kp=X["kp"].where(X.index != X.index[3], np.nan)), y), "finite"),
        (lambda X, y: (X.iloc[:8], y[:8]), "too few"),
        (lambda X, y: (X.drop(columns="kd"), y), "'kd'"),
        (lambda X, y: (X.to_numpy()[:, :4], y), "shape"),
        (lambda X, y: (X.assign(angle_deg=X["angle_deg"] * 10), y), "angle_deg"),
        (lambda X, y: (X, np.where(y, 2, 0)), "0/1"),
        (lambda X, y: (X, y[:-1]), "one per row"),
        (lambda X, y: (X, None), "y is None"),
        (lambda X, y: (sparse.csr_matrix(X.to_numpy()), y), "sparse"),
        (lambda X, y: (X.to_numpy() + 0j, y), "Complex"),
        (lambda X, y: (_object_array(X, (4, 2), "0.5"), y), "numeric; its object array holds '0.5'"),
    ],
    ids=["one_class", "nan", "too_few", "missing_column", "wrong_shape", "out_of_range", "y_not_01",
         "y_length", "y_none", "sparse", "complex", "string_in_object_array"],
)
def test_degenerate_data_raise_naming_the_problem(sweep400, mutate, message):
    d = sweep400.iloc[:50]
    X, y = mutate(d[list(AXES)], d["success"].to_numpy())
    with pytest.raises(ValueError, match=message):
        PerformanceModel().fit(X, y)


def test_an_object_array_of_numbers_is_read_as_numbers(sweep400, bernoulli400):
    X = sweep400[list(AXES)].iloc[:30]
    np.testing.assert_array_equal(bernoulli400.predict_proba(_object_array(X)), bernoulli400.predict_proba(X))


def test_a_column_vector_y_is_ravelled_with_a_data_conversion_warning(sweep400):
    from sklearn.exceptions import DataConversionWarning

    d = sweep400.iloc[:50]
    with pytest.warns(DataConversionWarning, match="column-vector y"):
        model = PerformanceModel().fit(d[list(AXES)], d[["success"]].to_numpy())
    ref = PerformanceModel().fit(d[list(AXES)], d["success"])
    np.testing.assert_array_equal(model.predict_success(_grid(20)), ref.predict_success(_grid(20)))


def test_predicting_before_fit_raises_not_fitted():
    from sklearn.exceptions import NotFittedError

    for method in ("predict", "predict_proba", "predict_success", "latent", "prob_above", "in_region"):
        with pytest.raises(NotFittedError, match="not fitted"):
            getattr(PerformanceModel(), method)(_grid(3))


@pytest.mark.parametrize("kw", [{"n_inducing": 16, "batch_size": 64, "n_iter": 5},
                                {"likelihood": "gaussian", "n_iter": 5}], ids=["sparse_variational", "exact_gaussian"])
def test_gpytorch_fits_pickle_and_predict_alike_after_loading(sweep400, kw):
    import pickle

    d = sweep400.iloc[:120]
    model = PerformanceModel(**kw).fit(d[list(AXES)], d["success"])
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(model)).predict_proba(_grid(20)),
                                  model.predict_proba(_grid(20)))


def test_predicting_outside_the_design_ranges_raises(bernoulli400):
    X = _grid(5)
    X[2, 1] = 0.5236 * 100
    with pytest.raises(ValueError, match="angle_deg.*row 2"):
        bernoulli400.predict_success(X)


def test_bernoulli_on_sweep400_beats_constant_on_sweep2000(bernoulli400, sweep400, sweep2000):
    p = bernoulli400.predict_success(sweep2000[list(AXES)])
    model_ll = metrics.log_loss(sweep2000["success"], p)
    const_ll = _constant_log_loss(sweep400["success"], sweep2000["success"])
    assert model_ll <= const_ll - LOGLOSS_MARGIN, (model_ll, const_ll)


def test_lengthscales_are_in_feature_units(bernoulli400):
    scaled = bernoulli400._ls_scaled
    for f, s, span in zip(AXES, scaled, [1, 30, 2, 0.05, 0.01]):
        assert bernoulli400.lengthscales_[f] == pytest.approx(s * span)


def test_sparse_path_uses_minibatches_and_predicts_held_out(sweep2000, sweep400):
    X, y = sweep2000[list(AXES)], sweep2000["success"]
    model = PerformanceModel(n_inducing=48, batch_size=256, n_iter=250, learning_rate=0.05, seed=1).fit(X, y)
    assert model.method_ == "sparse_variational"
    assert model.inducing_points_.shape == (48, 5)
    assert len(model.loss_curve_) == 250
    # Held-out accuracy on the 400 other trials, against the base rate (0.54) with margin:
    # the 400-trial Laplace model reaches about 0.97.
    assert model.score(sweep400[list(AXES)], sweep400["success"]) >= 0.85


@pytest.fixture(scope="module")
def between1200(sweep2000):
    """A default fit of 1200 trials (LAPLACE_MAX_N < 1200 <= EXACT_MAX_N), and the Laplace fit of its warm-start subset."""
    d = sweep2000.iloc[:1200]
    X, y = d[list(AXES)], d["success"]
    sub = np.sort(np.random.default_rng(0).choice(len(d), size=performance_model.LAPLACE_MAX_N, replace=False))
    return PerformanceModel(seed=0).fit(X, y), PerformanceModel(seed=0).fit(X.iloc[sub], y.iloc[sub]), X, y


def test_between_laplace_and_sparse_sizes_the_full_batch_variational_path_is_taken(between1200, sweep400):
    model, _, X, _ = between1200
    assert performance_model.LAPLACE_MAX_N < len(X) <= performance_model.EXACT_MAX_N
    assert model.method_ == "variational"
    assert model.inducing_points_.shape == (256, 5)
    # It stops on the ELBO's plateau, well before its cap: the loss fell by less than
    # the tolerance over the last window.
    assert len(model.loss_curve_) == model.n_iter_ < performance_model._VARIATIONAL_MAX_ITER
    last = model.loss_curve_[-1 - performance_model._ELBO_WINDOW:]
    assert last[0] - last[-1] < performance_model._ELBO_TOL * abs(last[-1])
    assert model.score(sweep400[list(AXES)], sweep400["success"]) >= 0.9


def test_the_variational_posterior_beats_the_laplace_one_held_out(between1200, sweep400):
    # The premise of the path: on the near-deterministic outcomes the Laplace posterior
    # is over-cautious; the variational refinement of the kernel it found does better.
    # Measured on sweep400: 0.088 nats a trial for the Laplace fit of the 1000-trial
    # warm-start subset, 0.060 for the variational fit of all 1200.
    model, lap, _, _ = between1200
    Xt, yt = sweep400[list(AXES)], sweep400["success"]
    assert lap.method_ == "laplace"
    assert metrics.log_loss(yt, model.predict_success(Xt)) <= metrics.log_loss(yt, lap.predict_success(Xt)) - 0.01


def test_the_full_batch_variational_path_starts_from_the_laplace_fit_of_a_seeded_subset(between1200):
    _, lap, X, y = between1200
    # One step at a negligible learning rate: the kernel is where the warm start put it.
    model = PerformanceModel(n_iter=1, learning_rate=1e-9, seed=0).fit(X, y)
    assert model.method_ == "variational" and model.n_iter_ == 1
    np.testing.assert_allclose(model._ls_scaled, lap._ls_scaled, rtol=1e-6)
    assert model.outputscale_ == pytest.approx(lap.outputscale_, rel=1e-6)


def test_the_full_batch_variational_path_is_deterministic_and_pickles(sweep2000, monkeypatch):
    import pickle

    monkeypatch.setattr(performance_model, "LAPLACE_MAX_N", 100)  # the path at a test's size
    d = sweep2000.iloc[:300]
    X, y = d[list(AXES)], d["success"]
    m1 = PerformanceModel(seed=3, n_iter=30).fit(X, y)
    m2 = PerformanceModel(seed=3, n_iter=30).fit(X, y)
    assert m1.method_ == "variational" and m1.inducing_points_.shape == (256, 5)
    np.testing.assert_array_equal(m1.predict_success(_grid()), m2.predict_success(_grid()))
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(m1)).predict_proba(_grid(20)),
                                  m1.predict_proba(_grid(20)))


def test_shuffled_labels_do_not_beat_constant(sweep400, sweep2000):
    # Negative control: with the labels permuted there is nothing to learn.
    y = np.random.default_rng(0).permutation(sweep400["success"].to_numpy())
    model = PerformanceModel().fit(sweep400[list(AXES)], y)
    p = model.predict_success(sweep2000[list(AXES)])
    model_ll = metrics.log_loss(sweep2000["success"], p)
    assert model_ll >= _constant_log_loss(y, sweep2000["success"]) - SHUFFLED_TOLERANCE


def test_laplace_gradient_matches_finite_differences():
    rng = np.random.default_rng(0)
    Z = rng.random((30, 5))
    ys = np.where(rng.random(30) < 0.5, 1.0, -1.0)
    theta = np.log([3.0, 0.7, 0.3, 0.4, 2.0, 3.0])

    def value(t):
        return performance_model._Laplace(Z, ys, 0.1).objective(t)[0]

    _, grad = performance_model._Laplace(Z, ys, 0.1).objective(theta)
    h = 1e-6
    fd = [(value(theta + e) - value(theta - e)) / (2 * h) for e in np.eye(6) * h]
    np.testing.assert_allclose(grad, fd, rtol=1e-4, atol=1e-6)


def _dense_laplace_log_q(Z, ys, mean, theta):
    """Reference: R&W Alg. 3.1 with every trial in every matrix (no active set)."""
    from scipy import linalg

    K = performance_model._rbf(Z, Z, np.exp(theta[1:]), np.exp(theta[0]))
    f = np.full(len(ys), mean)
    for _ in range(200):
        logp, d1, w, _ = performance_model._probit_derivatives(f, ys)
        sw = np.sqrt(w)
        L = linalg.cholesky(np.eye(len(f)) + sw[:, None] * K * sw[None, :], lower=True)
        b = w * (f - mean) + d1
        a = b - sw * linalg.cho_solve((L, True), sw * (K @ b))
        f_new = mean + K @ a
        if np.max(np.abs(f_new - f)) < 1e-12:
            break
        f = f_new
    logp, _, w, _ = performance_model._probit_derivatives(f, ys)
    sw = np.sqrt(w)
    L = linalg.cholesky(np.eye(len(f)) + sw[:, None] * K * sw[None, :], lower=True)
    return -0.5 * a @ (f - mean) + logp.sum() - np.log(np.diag(L)).sum()


def test_laplace_on_the_active_trials_equals_the_dense_computation():
    # Well-separated classes and a large signal variance: most trials sit far on the
    # right side of the boundary, drop out of the active set, and must not change
    # the marginal likelihood or its gradient.
    rng = np.random.default_rng(1)
    Z = rng.random((120, 5))
    ys = np.where(Z[:, 0] + 0.2 * Z[:, 1] > 0.6, 1.0, -1.0)
    theta = np.log([300.0, 0.3, 0.5, 5.0, 5.0, 5.0])
    lap = performance_model._Laplace(Z, ys, 0.2)
    value, grad = lap.objective(theta)
    assert lap._last["active"].size < 0.8 * len(ys)  # the restriction is exercised
    assert -value == pytest.approx(_dense_laplace_log_q(Z, ys, 0.2, theta), rel=1e-9)
    h = 1e-6
    fd = [(performance_model._Laplace(Z, ys, 0.2).objective(theta + e)[0]
           - performance_model._Laplace(Z, ys, 0.2).objective(theta - e)[0]) / (2 * h) for e in np.eye(6) * h]
    np.testing.assert_allclose(grad, fd, rtol=1e-4, atol=1e-5)


# --- ice is an indicator: 0 or 1, or a stated probability of ice ------------------------------

PREDICTING = ("predict", "predict_proba", "predict_success", "prob_above", "in_region", "score")


def _ask(model, method, X, **kw):
    if method == "score":
        return model.score(X, np.ones(len(X), bool))
    return getattr(model, method)(X, **kw)


def test_fractional_ice_is_refused_in_fit_naming_the_row(sweep400):
    d = sweep400.iloc[:50]
    X = d[list(AXES)].astype(float)
    X.loc[X.index[3], "ice"] = 0.5
    with pytest.raises(ValueError, match=rf"'ice' must be 0 or 1 \(ice patch absent or present\); "
                                         rf"row {X.index[3]} has 0.5 .*threshold"):
        PerformanceModel().fit(X, d["success"])
    with pytest.raises(ValueError, match="'ice' must be 0 or 1.*row 3 has 0.5"):
        PerformanceModel().fit(X.to_numpy(), d["success"])
    with pytest.raises(TypeError):  # a model is always fitted on 0/1 ice: there is no fit-time option
        PerformanceModel().fit(X, d["success"], ice="probability")


@pytest.mark.parametrize("method", PREDICTING + ("latent",))
def test_fractional_ice_is_refused_by_every_predicting_method_by_default(bernoulli400, method):
    X = _grid(5)
    X[2, 0] = 0.5
    hint = {"latent": r"predict_success\(X, ice='probability'\)", "score": "observed"}.get(method, "ice='probability'")
    with pytest.raises(ValueError, match=rf"'ice' must be 0 or 1 \(ice patch absent or present\); "
                                         rf"row 2 has 0.5 .*{hint}"):
        _ask(bernoulli400, method, X)


def test_ice_out_of_its_limits_is_refused_even_as_a_probability(bernoulli400):
    X = _grid(5)
    X[1, 0] = 1.5
    with pytest.raises(ValueError, match=r"'ice' must lie in \[0, 1\].*row 1 has 1.5"):
        bernoulli400.predict_success(X, ice="probability")


def test_the_ice_option_is_checked_by_name(bernoulli400):
    for method in PREDICTING[:-1]:
        with pytest.raises(ValueError, match="ice must be 'binary' or 'probability'; got 'soft'"):
            getattr(bernoulli400, method)(_grid(3), ice="soft")


def _with_ice(X, q):
    out = X.copy()
    out[:, 0] = q
    return out


@pytest.mark.parametrize("fixture", ["bernoulli400", "gaussian100"])
def test_a_probability_of_ice_gives_the_mixture_of_the_two_ice_states(request, fixture):
    model = request.getfixturevalue(fixture)
    X = _grid(300)
    q = np.random.default_rng(1).uniform(0, 1, len(X))
    q[:3] = [0.0, 1.0, 0.5]
    Xq, X0, X1 = _with_ice(X, q), _with_ice(X, 0.0), _with_ice(X, 1.0)
    p0, p1 = model.predict_success(X0), model.predict_success(X1)
    p = model.predict_success(Xq, ice="probability")
    np.testing.assert_allclose(p, (1 - q) * p0 + q * p1, rtol=1e-12, atol=1e-15)
    assert np.all((p >= np.minimum(p0, p1) - 1e-15) & (p <= np.maximum(p0, p1) + 1e-15))
    assert (p0 != p1).mean() > 0.5  # ice matters on the grid: the mixture is not trivially either end
    # at q = 0 and q = 1 the mixture is the ice state itself, exactly
    np.testing.assert_array_equal(model.predict_success(X0, ice="probability"), p0)
    np.testing.assert_array_equal(model.predict_success(X1, ice="probability"), p1)
    np.testing.assert_array_equal(model.predict_proba(Xq, ice="probability")[:, 1], p)
    np.testing.assert_array_equal(model.predict(Xq, ice="probability"), p >= 0.5)
    np.testing.assert_array_equal(model.in_region(Xq, 0.8, ice="probability"), p >= 0.8)
    a0, a1 = model.prob_above(X0, 0.8), model.prob_above(X1, 0.8)
    a = model.prob_above(Xq, 0.8, ice="probability")
    np.testing.assert_allclose(a, (1 - q) * a0 + q * a1, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(model.prob_above(X1, 0.8, ice="probability"), a1)
    np.testing.assert_array_equal(model.in_region(Xq, 0.8, "probabilistic", 0.9, ice="probability"), a >= 0.9)


def test_binary_ice_predicts_as_before_whatever_the_option(bernoulli400):
    X = _grid(50)  # ice 0/1: both readings agree
    np.testing.assert_allclose(bernoulli400.predict_success(X, ice="probability"),
                               bernoulli400.predict_success(X), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("kw, match", [
    ({"learning_rate": "0.05"}, r"learning_rate must be a finite number > 0; got '0.05'"),
    ({"learning_rate": -1.0}, r"learning_rate must be a finite number > 0; got -1.0"),
    ({"n_iter": 0}, r"n_iter must be a positive integer \(or None\); got 0"),
    ({"likelihood": "poisson"}, "likelihood must be 'bernoulli' or 'gaussian'"),
])
def test_bad_settings_are_refused_by_name_before_fitting(sweep400, kw, match):
    with pytest.raises(ValueError, match=match):
        PerformanceModel(**kw).fit(sweep400[list(AXES)], sweep400["success"])


def test_a_model_on_another_models_kernel_keeps_it_and_fits_only_the_latent(sweep400):
    X, y = sweep400[list(AXES)], sweep400["success"]
    base = PerformanceModel(seed=0).fit(X.iloc[:200], y.iloc[:200])
    other = PerformanceModel(seed=0, kernel_of=base).fit(X.iloc[200:], y.iloc[200:])
    assert other.lengthscales_ == base.lengthscales_ and other.outputscale_ == base.outputscale_
    assert other.n_iter_ == 0 and not np.allclose(other.predict_success(X), base.predict_success(X))
    with pytest.raises(ValueError, match="kernel_of must be a PerformanceModel fitted on the Laplace path"):
        PerformanceModel(kernel_of=PerformanceModel()).fit(X, y)


def test_the_joint_latent_covariance_agrees_with_the_marginal_variances_and_round_trips(sweep400):
    X, y = sweep400[list(AXES)], sweep400["success"]
    model = PerformanceModel(seed=0).fit(X, y)
    mu, cov = model.latent_cov(X.iloc[:30])
    mean, var = model.latent(X.iloc[:30])
    assert np.allclose(mu, mean) and np.allclose(np.diag(cov), var, rtol=1e-8, atol=1e-10)
    assert np.all(np.linalg.eigvalsh(cov) > -1e-8)
    back = PerformanceModel.from_laplace_arrays(model.laplace_arrays(), seed=0)
    assert np.array_equal(back.predict_success(X), model.predict_success(X))


def test_a_lengthscale_prior_keeps_an_axis_the_data_barely_show_off_the_bound():
    """Outcomes that depend on the angle alone: the evidence sends the other length-scales to the bound (50
    design ranges); a prior N(0, 0.5²) on the log length-scales holds them near one range, and the
    evidence reported is the evidence itself, at most the unpenalised optimum's."""
    rng = np.random.default_rng(3)
    X = np.column_stack([rng.integers(0, 2, 80), rng.uniform(0, 30, 80), rng.uniform(0.01, 2, 80),
                         rng.uniform(0, 0.05, 80), rng.uniform(0, 0.01, 80)])
    y = rng.random(80) < special.expit(0.5 * (15.0 - X[:, 1]))
    free = PerformanceModel(seed=0).fit(X, y)
    held = PerformanceModel(seed=0, lengthscale_prior=(0.0, 0.5)).fit(X, y)
    assert free._ls_scaled.max() > 40
    assert held._ls_scaled.max() < 10 and held._ls_scaled.min() > 0.05
    assert held.log_marginal_likelihood_ <= free.log_marginal_likelihood_ + 1e-6


@pytest.mark.parametrize("prior, message", [((0.0,), r"lengthscale_prior must be \(mean, sd\)"),
                                            ((0.0, 0.0), "lengthscale_prior sd must be"),
                                            ((float("nan"), 1.0), "lengthscale_prior mean must be")])
def test_a_bad_lengthscale_prior_is_named(prior, message, sweep400):
    with pytest.raises(ValueError, match=message):
        PerformanceModel(lengthscale_prior=prior).fit(sweep400[list(AXES)], sweep400["success"])

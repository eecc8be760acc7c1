import numpy as np
import pytest
from sklearn.exceptions import NotFittedError

from attainment_lite.mapping.maps import LinearFeatureMap


def test_two_calibration_images_give_the_papers_lines():
    ice = LinearFeatureMap(["ice"]).fit([[1.26], [0.35]], [[1.0], [0.0]])
    angle = LinearFeatureMap(["angle_deg"]).fit([[0.095], [-1.63]], [[0.0], [30.0]])
    assert ice.coef_[0] == pytest.approx(1.10, abs=0.005)
    assert ice.intercept_[0] == pytest.approx(-0.38, abs=0.005)
    assert angle.coef_[0] == pytest.approx(-17.39, abs=0.005)
    assert angle.intercept_[0] == pytest.approx(1.65, abs=0.005)
    assert ice.describe() == ["ice = 1.10·x − 0.38"]


def test_transform_and_inverse_round_trip():
    m = LinearFeatureMap().fit(np.array([[0.0, 1.0], [1.0, 3.0], [2.0, 2.0]]),
                               np.array([[1.0, 0.0], [3.0, 10.0], [5.0, 5.0]]))
    x = np.array([[0.3, 1.7], [1.5, 2.2]])
    assert np.allclose(m.inverse_transform(m.transform(x)), x)


def test_identical_latents_are_refused_with_feature_named():
    with pytest.raises(ValueError, match="feature 'ice'.*two distinct"):
        LinearFeatureMap(["ice"]).fit([[0.5], [0.5]], [[0.0], [1.0]])


def test_nan_and_shape_mismatch_are_refused():
    with pytest.raises(ValueError, match="latents must be finite; row 1"):
        LinearFeatureMap().fit([[0.0], [np.nan]], [[0.0], [1.0]])
    with pytest.raises(ValueError, match="shape"):
        LinearFeatureMap().fit([[0.0], [1.0]], [[0.0, 1.0], [1.0, 2.0]])
    with pytest.raises(NotFittedError, match="not fitted"):
        LinearFeatureMap().transform([[1.0]])


def test_one_feature_physical_may_be_1d_but_latents_must_be_2d():
    m = LinearFeatureMap(["ice"]).fit([[1.26], [0.35]], [1.0, 0.0])
    assert m.coef_[0] == pytest.approx(1.10, abs=0.005)
    with pytest.raises(ValueError, match="latents must be a non-empty 2-D array.*Reshape your data"):
        LinearFeatureMap().fit([1.26, 0.35], [1.0, 0.0])
    with pytest.raises(ValueError, match="Reshape your data"):
        m.transform([0.8])
    with pytest.raises(ValueError, match=r"latents has 0 feature\(s\)"):
        LinearFeatureMap().fit(np.empty((3, 0)), np.empty((3, 0)))


def test_every_method_of_an_unfitted_map_raises_not_fitted():
    for call in (lambda m: m.transform([[1.0]]), lambda m: m.inverse_transform([[1.0]]), lambda m: m.describe()):
        with pytest.raises(NotFittedError, match="not fitted"):
            call(LinearFeatureMap())

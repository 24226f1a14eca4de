import numpy as np
import pytest

import exohand as eh
from exohand.calibration import calibrate
from exohand.experiments import calibration_run
from exohand.testbed import PlantParameters, Testbed


def test_calibration_fits_the_exo_to_finger_map():
    params = PlantParameters()
    nominal, qe, qf = calibration_run(params, 2, duration=6.0)
    cal = calibrate(nominal, qe, qf, max_iterations=12)
    assert cal.rms_after < 0.1 * cal.rms_before
    assert cal.rms_after < np.radians(0.3)
    # The fitted sensor offsets point the right way (the plant's are known here).
    plant = Testbed(params, seed=2)
    assert np.sign(cal.exo_offset[0]) == np.sign(plant._offsets_exo[0]) or (
        abs(plant._offsets_exo[0]) < np.radians(0.1))
    # And it generalises: fresh postures, model vs plant.
    qf_test = np.radians([[20.0, 40.0], [40.0, 60.0], [30.0, 30.0]])
    qe_true = plant.plant_exo.exo_angles(qf_test)
    err_nom = np.abs(nominal.exo.finger_angles(qe_true) - qf_test).max()
    err_cal = np.abs(cal.models.exo.finger_angles(qe_true) - qf_test).max()
    assert err_cal < 0.3 * err_nom


def test_calibration_input_errors():
    nominal, qe, qf = calibration_run(PlantParameters(), 1, duration=1.0)
    with pytest.raises(eh.InvalidInputError, match="N >= 20"):
        calibrate(nominal, qe[:5], qf[:5])
    with pytest.raises(eh.InvalidInputError, match=r"exo_angles must have shape"):
        calibrate(nominal, qe[:, :1], qf)

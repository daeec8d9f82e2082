"""State and excitation estimation on a reduced shaft model: no ROS, time passed in.

=====================  ==========================================================================
module                 what it does
=====================  ==========================================================================
:mod:`.plant`          the contract (:class:`Plant`): per speed the one-step maps and the sensor
                       and force output maps; :class:`ReducedPlant` for any ReducedModel,
                       :func:`plant_from_spec` with the model file's sensors
:mod:`.observability`  the harmonic (PBH) test of each source's amplitude and its Cramer-Rao std
:mod:`.tables`         the augmented system [x, b] on a speed grid, process-noise tuning rule,
                       steady-state gains from the discrete Riccati equation
:mod:`.filter`         :class:`KalmanEstimator`: ``steady`` (blended steady-state gains, the
                       default) or ``full`` (covariance update every step); partial sample
                       rows, a per-sample Mahalanobis gate, snapshot/restore
:mod:`.consistency`    NIS and NEES statistics against their chi-square bounds
:mod:`.offline`        a recorded run: estimate and open-loop twin, scores against a truth
:mod:`.thresholds`     alarm thresholds from one false-alarm budget (chi-square quantiles, CUSUM
                       heights by Brook-Evans and Siegmund) and the :class:`Detection` result
:mod:`.residual`       :class:`ResidualTest`: windowed chi-square and CUSUM on the NIS (a change
                       the model cannot explain), with a learned baseline and the onset
:mod:`.tracked`        :class:`TrackedTest`: CUSUM of an identified amplitude against its baseline
                       (a change the filter tracks: excitation growth)
:mod:`.detect`         :class:`FaultDetector`: both tests on one budget, and the rule that names
                       the cause (a model change or the excitation)
:mod:`.iso20816`       :class:`BandRms`: each accelerometer's RMS velocity 10-1000 Hz and RMS
                       acceleration 0.1-10 Hz (ISO 20816-21) over a window, against zone limits
=====================  ==========================================================================

Layer (docs/architecture.md): above analysis, monitor and fatigue, below twin; it imports config, model,
reduction and sim only.
"""
from .consistency import nees, nis_bounds, window_nis_fraction
from .detect import DetectorSettings, FaultAlarm, FaultDetector
from .filter import VARIANTS, EstimateBatch, EstimatorSnapshot, KalmanEstimator
from .iso20816 import BandRms, BandRmsSettings, ZoneLimits
from .observability import amplitude_std_after, harmonic_sensor_response
from .plant import Plant, ReducedPlant, SpecSensors, exact_step_maps, plant_from_spec, rotation
from .residual import Alarm, ResidualRun, ResidualSettings, ResidualTest, ResidualThresholds
from .tables import FilterTables, NoiseSettings, build_tables, speed_grid, steady_state_gain, subset_tables
from .thresholds import Detection
from .tracked import TrackedSettings, TrackedTest, amplitude_correlation_s

__all__ = ["Plant", "ReducedPlant", "SpecSensors", "plant_from_spec",
           "exact_step_maps", "rotation", "amplitude_std_after", "harmonic_sensor_response",
           "FilterTables", "NoiseSettings", "build_tables", "speed_grid", "steady_state_gain", "subset_tables",
           "KalmanEstimator", "EstimateBatch", "EstimatorSnapshot", "VARIANTS", "nis_bounds", "window_nis_fraction",
           "nees", "Detection", "Alarm",
           "ResidualRun", "ResidualSettings", "ResidualTest", "ResidualThresholds", "TrackedSettings", "TrackedTest",
           "amplitude_correlation_s", "BandRms", "BandRmsSettings", "ZoneLimits", "DetectorSettings", "FaultDetector",
           "FaultAlarm"]

"""skidder.analytic: the linear reference (numpy and scipy only).

Parameters, the 3-DOF and 13-DOF ride models, terrain excitation, frequency
response and spectra, ISO 2631-1 exposure. Units SI; PSDs one-sided per Hz.
"""

from ._params import Params as Params, ParameterError as ParameterError
from ._params import load_params as load_params, shipped_sets as shipped_sets
from ._models import LinearModel as LinearModel, model13 as model13, model3 as model3
from ._models import COORDS13 as COORDS13, COORDS3 as COORDS3, rigid_equivalent as rigid_equivalent
from ._models import output_points as output_points, WHEELS as WHEELS
from ._response import Mode as Mode, modes as modes, ModalForm as ModalForm
from ._response import modal_form as modal_form, frf as frf, frf_solve as frf_solve
from ._response import output_psd as output_psd
from ._terrain import TerrainPSD as TerrainPSD, TerrainError as TerrainError, terrain as terrain
from ._terrain import TERRAIN_PRESETS as TERRAIN_PRESETS, ISO8608_CLASSES as ISO8608_CLASSES
from ._terrain import cross_slope as cross_slope, wheel_input as wheel_input
from ._terrain import WheelInput as WheelInput, TRACK_MODELS as TRACK_MODELS
from ._terrain import left_track_factor as left_track_factor
from ._response import element_transfer as element_transfer
from ._response import element_force_psd as element_force_psd, static_tire_loads as static_tire_loads
from ._response import tensile_fraction as tensile_fraction, GRAVITY as GRAVITY
from ._ride import RIDE_CHANNELS as RIDE_CHANNELS, ride_psd as ride_psd, ride_rms as ride_rms
from ._iso2631 import ISOError as ISOError, WEIGHTINGS as WEIGHTINGS, weighting as weighting
from ._iso2631 import weighting_zpk as weighting_zpk, weighting_sos as weighting_sos
from ._iso2631 import weight_signal as weight_signal, band_rms as band_rms, rms as rms
from ._iso2631 import vdv as vdv, mtvv as mtvv, crest_factor as crest_factor, a_v as a_v
from ._iso2631 import a8_eq19 as a8_eq19, a8_eu as a8_eu, vdv_exposure as vdv_exposure
from ._iso2631 import eu_class as eu_class
from ._records import RecordError as RecordError, Record as Record, read_record as read_record
from ._records import Geometry as Geometry, geometry_from_params as geometry_from_params
from ._records import motions as motions, welch_psd as welch_psd, welch_band as welch_band
from ._records import welch_dof as welch_dof
from ._records import welch_expectation as welch_expectation, exposure as exposure
from ._records import compare_exposures as compare_exposures, synthesize_record as synthesize_record
from ._identify import identify_terrain as identify_terrain, Identification as Identification
from ._batch import RideBatch as RideBatch, design_grid as design_grid, PAPER_BOUNDS as PAPER_BOUNDS
from ._batch import design_inputs as design_inputs
from ._sensitivity import one_at_a_time as one_at_a_time, sobol as sobol

"""Measured data, no model: trials and their files, parameter files, signal processing, EMG.

The trial classes (``trials``), their readers and writers (CSV: ``csv_files``; C3D:
``c3d_read`` on ``c3d_file``, ``c3d_write``), ``read_trial`` dispatching on the file
(``reading``), parameter files (``paramfile``), filters, derivatives and cycles
(``processing``) and the agreement of EMG with predicted activations (``emg``)."""
from kneestab.data.c3d_read import read_knee_bend_c3d, read_leg_press_c3d
from kneestab.data.c3d_write import write_knee_bend_c3d, write_leg_press_c3d
from kneestab.data.csv_files import (
    read_emg_csv,
    read_knee_bend_csv,
    read_leg_press_csv,
    write_csv,
    write_emg_csv,
)
from kneestab.data.emg import (
    Agreement,
    agreement,
    best_interval,
    compare_emg,
    emg_envelope,
    group_of,
    lagged_correlation,
    mvc_amplitude,
    normalise_emg,
    percent_mvc,
)
from kneestab.data.paramfile import (
    all_parameter_names,
    legpress_only_names,
    model_parameter_names,
    read_params,
    write_params,
)
from kneestab.data.processing import (
    ForceConsistency,
    Kinematics,
    MeanSD,
    cycle_features,
    derivatives,
    detect_cycles,
    force_consistency,
    knee_bend_kinematics,
    lowpass,
    mean_sd,
    resample,
    sampling_rate,
)
from kneestab.data.reading import read_trial
from kneestab.data.trials import (
    KINDS,
    EmgRecording,
    KneeBendTrial,
    LegPressTrial,
    TrialSource,
    check_range,
)

__all__ = ["Agreement", "agreement", "compare_emg", "group_of", "lagged_correlation",
           "all_parameter_names", "legpress_only_names", "model_parameter_names", "read_params",
           "write_params", "ForceConsistency", "Kinematics", "MeanSD", "best_interval",
           "cycle_features", "derivatives", "detect_cycles", "emg_envelope", "force_consistency",
           "knee_bend_kinematics", "lowpass", "mean_sd", "mvc_amplitude", "normalise_emg",
           "percent_mvc", "resample", "sampling_rate", "KINDS", "EmgRecording", "KneeBendTrial",
           "LegPressTrial", "TrialSource", "check_range", "read_emg_csv", "read_knee_bend_c3d",
           "read_knee_bend_csv", "read_leg_press_c3d", "read_leg_press_csv", "read_trial",
           "write_csv", "write_emg_csv", "write_knee_bend_c3d", "write_leg_press_c3d"]

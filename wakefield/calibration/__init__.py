"""Calibration against measured trials: read logs, replay them through the simulator, find the
residual, trace it to missing physical effects and report the error before and after."""

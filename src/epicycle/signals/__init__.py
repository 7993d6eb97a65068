"""The signals layer: the virtual ring sensor and housing accelerometer, spectra and order
amplitudes, signal files in, TSA and condition indicators.  Works on arrays and typed parameters."""

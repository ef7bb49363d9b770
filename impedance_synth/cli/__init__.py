"""The ``impedance-synth`` command line (`impedance_synth.cli.app.app`), one module per command group."""

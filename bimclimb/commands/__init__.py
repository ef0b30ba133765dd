"""CLI subcommands other than ``compile``, one module each, loaded lazily by
:mod:`bimclimb.cli` (see ``LAZY_COMMANDS``)."""

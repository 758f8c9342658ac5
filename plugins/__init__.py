"""rcmcal's builtin plugins, registered through the ``rcmcal`` entry-point group."""

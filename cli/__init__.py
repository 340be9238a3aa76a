"""The ``navsim`` command line: parses, calls, prints. No logic lives here."""

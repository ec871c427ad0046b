"""The ``panoconv`` command line (installed as the package ``panoconv_cli``)."""

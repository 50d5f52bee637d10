"""Test-suite settings: property-based tests draw the same examples on every run, so a
result is reproducible on a clean checkout (fuzz more broadly with ``--hypothesis-seed``
and the ``explore`` profile: ``pytest --hypothesis-profile=explore``)."""

from hypothesis import settings

settings.register_profile("leosim", derandomize=True, database=None, deadline=None)
settings.register_profile("explore", deadline=None, max_examples=5000)
settings.load_profile("leosim")

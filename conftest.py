"""Test-session settings shared by the tests and the package's doctests."""

import os
import tempfile


def pytest_configure(config):
    """Compiled libraries in a fresh directory of this session, not the user's cache: the
    suite runs the uncompiled path unless a test compiles on purpose (into its own folder)."""
    os.environ["CCM_OPT_CACHE_DIR"] = tempfile.mkdtemp(prefix="ccm_opt_test_cache_")

"""Find the YAML files a package installs under share/<package>/config (or its source)."""

import os
from pathlib import Path


def config_dir(package, subdir, module_file):
    """
    Return share/<package>/config/<subdir>, or <source>/config/<subdir> without an index.

    module_file: __file__ of a module of that package (its parent's parent is the source
    package root, as in a --symlink-install build or a plain checkout).
    """
    try:
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory(package)) / 'config' / subdir
        if share.is_dir():
            return share
    except (ImportError, LookupError, ValueError, OSError):
        pass
    return Path(module_file).resolve().parents[1] / 'config' / subdir


def names_a_file(source):
    """Return True when source looks like a file path rather than a preset name."""
    source = str(source)
    return os.sep in source or source.endswith(('.yaml', '.yml'))

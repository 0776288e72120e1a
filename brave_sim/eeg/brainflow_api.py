"""BrainFlow, for every module of brave_sim that uses it: import its names from here.

BrainFlow 5 finds its native library through `pkg_resources` on Python 3.11, and setuptools
warns about that (a UserWarning, a source line and a path) the first time a board is used; a
user of a brave command should see only the command's own sentence. That one warning is
filtered here, before BrainFlow is imported; any other warning is left as it is.
"""
from __future__ import annotations

import warnings

#: the message setuptools' pkg_resources warns with on import
PKG_RESOURCES_WARNING = r"pkg_resources is deprecated as an API"

warnings.filterwarnings("ignore", message=PKG_RESOURCES_WARNING, category=UserWarning)

from brainflow.board_shim import BoardIds, BoardShim, BrainFlowInputParams  # noqa: E402
from brainflow.data_filter import DataFilter  # noqa: E402
from brainflow.exit_codes import BrainFlowError, BrainFlowExitCodes  # noqa: E402

__all__ = ["BoardIds", "BoardShim", "BrainFlowError", "BrainFlowExitCodes", "BrainFlowInputParams",
           "DataFilter", "PKG_RESOURCES_WARNING"]

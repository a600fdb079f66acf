"""Hydrodynamic models: the resistance of ``N`` spheres moving in a plane.

Each model is a :class:`Model` (a small pytree carrying its parameters) registered under a
name; the names ``"paper"``, ``"oseen"`` and ``"rpy"`` are accepted everywhere a model is.
``paper`` is the seed paper's printed first-order resistance, ``oseen`` the physical Oseen
mobility (half the paper's coupling), ``rpy`` the Rotne-Prager-Yamakawa mobility of finite
spheres (docs/model.md §2). A new model is one module here with a registered subclass of
:class:`Model`, imported below.
"""

# isort: off
# registration order is the order in which the models are listed
from vswim.hydro import paper as paper
from vswim.hydro import oseen as oseen
from vswim.hydro import rpy as rpy

# isort: on
from vswim.hydro.base import Mobility as Mobility
from vswim.hydro.base import Model as Model
from vswim.hydro.base import ModelLike as ModelLike
from vswim.hydro.base import get as get
from vswim.hydro.base import model_names as model_names
from vswim.hydro.base import register as register
from vswim.hydro.oseen import Oseen as Oseen
from vswim.hydro.paper import Paper as Paper
from vswim.hydro.rpy import RPY as RPY

#: The names of the models registered when vswim is imported.
MODELS: tuple[str, ...] = model_names()

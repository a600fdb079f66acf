"""Hydrodynamic models: the resistance of ``N`` spheres moving in a plane.

Each model is a :class:`Model` (a small pytree carrying its parameters) registered under a
name; the names ``"paper"``, ``"oseen"``, ``"rpy"``, ``"wall"`` and ``"blake"`` are accepted
everywhere a model is. ``paper`` is the seed paper's printed first-order resistance, ``oseen``
the physical Oseen mobility (half the paper's coupling), ``rpy`` the Rotne-Prager-Yamakawa
mobility of finite spheres (docs/model.md §2); ``wall`` and ``blake`` put a no-slip plane wall
at ``height`` below the robot, held in its plane (Rotne-Prager-Blake for finite spheres, and the
point-force Blake tensor; docs/model.md §7). A new model is one module here with a registered
subclass of :class:`Model`, imported below.
"""

# isort: off
# registration order is the order in which the models are listed
from vswim.hydro import paper as paper
from vswim.hydro import oseen as oseen
from vswim.hydro import rpy as rpy
from vswim.hydro import wall as wall

# isort: on
from vswim.hydro.base import Mobility as Mobility
from vswim.hydro.base import Model as Model
from vswim.hydro.base import ModelLike as ModelLike
from vswim.hydro.base import NormalConstraint as NormalConstraint
from vswim.hydro.base import block_matrix as block_matrix
from vswim.hydro.base import get as get
from vswim.hydro.base import model_class as model_class
from vswim.hydro.base import model_names as model_names
from vswim.hydro.base import pair_matrix as pair_matrix
from vswim.hydro.base import pair_separations as pair_separations
from vswim.hydro.base import register as register
from vswim.hydro.base import sphere_pairs as sphere_pairs
from vswim.hydro.oseen import Oseen as Oseen
from vswim.hydro.paper import Paper as Paper
from vswim.hydro.rpy import RPY as RPY
from vswim.hydro.wall import Blake as Blake
from vswim.hydro.wall import PlaneWall as PlaneWall
from vswim.hydro.wall import Wall as Wall

#: The names of every model registered when vswim is imported, in registration order.
ALL_MODELS: tuple[str, ...] = model_names()
#: The models of spheres in unbounded fluid (``paper``, ``oseen``, ``rpy``: those the closed
#: forms of docs/model.md §3 and §5 are about, compared side by side by ``vswim reproduce``).
MODELS: tuple[str, ...] = tuple(n for n in ALL_MODELS if model_class(n).far_field is None)
#: The models with a no-slip wall below the robot (``wall``, ``blake``; docs/model.md §7).
WALL_MODELS: tuple[str, ...] = tuple(n for n in ALL_MODELS if n not in MODELS)

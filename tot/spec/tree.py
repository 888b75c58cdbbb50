"""Spec of the spatial multibodies: ``type: tree`` (links joined by revolute / fixed joints,
full inertia tensors) and ``type: urdf`` (a URDF file read into the same tree, tot.spec.urdf).

Documented in docs/spec.md. Imported by tot.spec.bodies, which
registers both in BODY_TYPES.
"""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import AfterValidator, Field, PrivateAttr, ValidationInfo, field_validator, model_validator

from .base import _NAME_RE, MAX_NAME, NAME_CHARS, Num, Vec3, _Frozen, _short

INERTIA_TOL = 1e-12  # relative tolerance of the PSD and triangle checks (of the largest moment)
MAX_LINKS = 200


def _tree_point_names(points: dict) -> dict:
    for k in points:
        if k == "origin" or not k or "." in k:
            raise ValueError(f"point name {_short(k)} is reserved or malformed (not empty, no '.', not 'origin')")
    return points


TreePoints = Annotated[dict[str, Vec3], AfterValidator(_tree_point_names)]


def _name(x: str) -> str:
    if not _NAME_RE.fullmatch(x) or "." in x:
        raise ValueError(f"a name is 1 to {MAX_NAME} characters of {NAME_CHARS} without '.', got {_short(x)}")
    return x


Name = Annotated[str, AfterValidator(_name)]


class PayloadSpec(_Frozen):
    """A point mass carried at a body node: K += m/2 |v|^2, U -= m gravity . p (tot.model.build)."""

    node: str = Field(description="a node of a body (e.g. arm.l3.tip)")
    mass: Num = Field(gt=0, description="[kg]")


class OriginSpec(_Frozen):
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)


class JointSpec(_Frozen):
    """The joint between a link and its parent (URDF semantics)."""

    name: Name
    type: Literal["revolute", "fixed"]
    axis: Vec3 = (1.0, 0.0, 0.0)
    origin: OriginSpec = OriginSpec()

    @field_validator("axis")
    @classmethod
    def _axis(cls, v):
        if float(np.linalg.norm(v)) <= 1e-9:
            raise ValueError("the axis must be non-zero")
        return v


def check_inertia(inertia) -> None:
    """ValueError unless [ixx, iyy, izz, ixy, ixz, iyz] is positive semidefinite and its principal
    moments satisfy the triangle inequality (I_a + I_b >= I_c: a real mass distribution)."""
    lam = np.linalg.eigvalsh(inertia_matrix(inertia))
    tol = INERTIA_TOL * max(float(np.max(np.abs(lam))), 1e-300)
    if lam[0] < -tol:
        raise ValueError(f"the inertia is not positive semidefinite (principal moment {lam[0]:.3g})")
    if lam[0] + lam[1] < lam[2] - tol:
        raise ValueError(f"the principal moments {lam[0]:.4g}, {lam[1]:.4g}, {lam[2]:.4g} violate the "
                         "triangle inequality (I_1 + I_2 >= I_3)")


def inertia_matrix(v) -> np.ndarray:
    ixx, iyy, izz, ixy, ixz, iyz = (float(x) for x in v)
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


class LinkSpec(_Frozen):
    """One rigid link: its joint to the parent, mass, centre of mass, inertia, named points."""

    name: Name
    parent: str = Field(description="'world' or the name of an earlier link")
    joint: JointSpec
    mass: Num = Field(ge=0, description="[kg]")
    com: Vec3 = (0.0, 0.0, 0.0)
    inertia: list[Num] = Field(
        default=[0.0] * 6, min_length=6, max_length=6, description="[ixx, iyy, izz, ixy, ixz, iyz] about the mass centre [kg m^2]")
    inertia_rpy: Vec3 = (0.0, 0.0, 0.0)
    points: TreePoints = {}

    @field_validator("inertia")
    @classmethod
    def _inertia(cls, v):
        check_inertia(v)
        return v


def tree_errors(name: str, links) -> None:
    """ValueError (key: message, keys relative to the body) for a malformed tree."""
    seen, joints = set(), set()
    for i, x in enumerate(links):
        if x.parent != "world" and x.parent not in seen:
            raise ValueError(f"links.{i}.parent: {_short(x.parent)} is neither 'world' nor an earlier link")
        if x.name in seen or x.name == "world":
            raise ValueError(f"links.{i}.name: duplicate link name {_short(x.name)}")
        if x.joint.name in joints:
            raise ValueError(f"links.{i}.joint.name: duplicate joint name {_short(x.joint.name)}")
        seen.add(x.name)
        joints.add(x.joint.name)


class TreeSpec(_Frozen):
    """A kinematic tree of rigid links (revolute / fixed joints); q = the revolute joint angles
    in the order of the links (relative, as in URDF)."""

    type: Literal["tree"]
    name: str
    links: list[LinkSpec] = Field(min_length=1, max_length=MAX_LINKS)

    @model_validator(mode="after")
    def _tree(self) -> "TreeSpec":
        tree_errors(self.name, self.links)
        if not self.n_coords:
            raise ValueError("links: no revolute joint (the tree has no coordinate)")
        return self

    @property
    def n_coords(self) -> int:
        return sum(x.joint.type == "revolute" for x in self.links)

    def joint_names(self) -> list[str]:
        """The coordinates arm.<joint> of the revolute joints, in order."""
        return [f"{self.name}.{x.joint.name}" for x in self.links if x.joint.type == "revolute"]

    def node_names(self) -> list[str]:
        return [f"{self.name}.{x.name}.{p}" for x in self.links for p in ("origin", *x.points)]

    def part_names(self) -> list[str]:
        return [x.name for x in self.links]

    def tree(self) -> "TreeSpec":
        return self


class UrdfSpec(_Frozen):
    """A URDF file (relative to the spec's directory) read into a :class:`TreeSpec`
    (tot.spec.urdf), plus named points per link."""

    type: Literal["urdf"]
    name: str
    file: str = Field(min_length=1)
    points: dict[str, TreePoints] = Field(default={}, description="link name -> {point: [x, y, z]}")
    _tree: TreeSpec | None = PrivateAttr(default=None)

    @field_validator("file")
    @classmethod
    def _resolve(cls, v: str, info: ValidationInfo) -> str:
        """Relative to the spec's directory; kept absolute, so that a dumped spec (a sweep
        candidate, Problem.replace) re-parses from anywhere."""
        base = (info.context or {}).get("base_dir")
        path = Path(v).expanduser()
        return str(path if path.is_absolute() else (Path(base or ".") / path).resolve())

    @model_validator(mode="after")
    def _read(self) -> "UrdfSpec":
        from pydantic import ValidationError

        from .urdf import read_urdf

        data = read_urdf(Path(self.file), self.name, self.points)
        try:
            self._tree = TreeSpec.model_validate(data)
        except ValidationError as err:
            e = err.errors(include_url=False)[0]
            loc, msg = ".".join(str(x) for x in e["loc"]), e["msg"].removeprefix("Value error, ")
            if not loc and ": " in msg:  # the tree's own validator names its key
                loc, msg = msg.split(": ", 1)
            k = loc.split(".")[1] if loc.startswith("links.") else ""
            where = f"link {data['links'][int(k)]['name']!r} ({loc})" if k.isdigit() else f"the URDF's {loc}"
            raise ValueError(f"file: {where}: {msg}") from None
        return self

    @property
    def n_coords(self) -> int:
        return self.tree().n_coords

    def tree(self) -> TreeSpec:
        return self._tree

    def joint_names(self) -> list[str]:
        return self.tree().joint_names()

    def node_names(self) -> list[str]:
        return self.tree().node_names()

    def part_names(self) -> list[str]:
        return self.tree().part_names()

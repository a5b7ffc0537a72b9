"""The knowledge base as the planner sees it: frozen dataclasses, no pydantic, no YAML."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from functools import cached_property


class Direction(StrEnum):
    """A qualitative deviation from the normal value."""

    UP = "up"
    DOWN = "down"
    NORMAL = "normal"

    @property
    def sign(self) -> int:
        """+1 for up, -1 for down, 0 for normal (the encoding used in the ASP facts)."""
        return {"up": 1, "down": -1, "normal": 0}[self.value]

    @classmethod
    def from_sign(cls, sign: int) -> Direction:
        if sign > 0:
            return cls.UP
        if sign < 0:
            return cls.DOWN
        return cls.NORMAL

    def opposite(self) -> Direction:
        return Direction.from_sign(-self.sign)


class Reading(StrEnum):
    """What an observation says about a tag: a deviation, or an actuator at a limit.

    ``at-high-limit``/``at-low-limit`` are deviations up/down that also say the actuator cannot
    move further that way (a valve fully open or shut).
    """

    UP = "up"
    DOWN = "down"
    NORMAL = "normal"
    AT_HIGH_LIMIT = "at-high-limit"
    AT_LOW_LIMIT = "at-low-limit"

    @property
    def direction(self) -> Direction:
        """The deviation the reading shows (at-high-limit is up, at-low-limit down)."""
        return {
            "up": Direction.UP,
            "down": Direction.DOWN,
            "normal": Direction.NORMAL,
            "at-high-limit": Direction.UP,
            "at-low-limit": Direction.DOWN,
        }[self.value]

    @property
    def limit(self) -> Direction | None:
        """The direction the actuator can no longer move (None when not at a limit)."""
        if self is Reading.AT_HIGH_LIMIT:
            return Direction.UP
        if self is Reading.AT_LOW_LIMIT:
            return Direction.DOWN
        return None


class EquipmentState(StrEnum):
    """Whether a piece of equipment can act (format 2)."""

    IN_SERVICE = "in-service"
    OUT_OF_SERVICE = "out-of-service"  # under maintenance, isolated
    LOCKED = "locked"  # locked in its position (a valve locked open or shut)


class DelayClass(StrEnum):
    """How soon an effect shows after its cause.

    ``immediate``: within the instrument and valve lags (seconds); ``fast``: within a few
    minutes (integrating inventories such as the gas loop); ``slow``: tens of minutes (liquid
    level and temperature drifts through small couplings).
    """

    IMMEDIATE = "immediate"
    FAST = "fast"
    SLOW = "slow"

    @property
    def rank(self) -> int:
        """0, 1, 2 for immediate, fast, slow (the encoding used in the ASP facts)."""
        return {"immediate": 0, "fast": 1, "slow": 2}[self.value]


class ElementKind(StrEnum):
    VESSEL = "vessel"
    VALVE = "valve"
    CONTROLLER = "controller"
    SENSOR = "sensor"
    FEED = "feed"
    PUMP = "pump"
    HEATER = "heater"
    LINE = "line"
    UNIT = "unit"


class ManipulableKind(StrEnum):
    """What an operator can do with an element."""

    SETPOINT = "setpoint"  # move a controller's SV (controller stays in AUTO)
    OUTPUT = "output"  # move a controller's MV directly (override, needs MAN)
    MANUAL = "manual"  # move a hand-operated element
    MODE = "mode"  # switch a controller between its modes


class Observability(StrEnum):
    """Where an operator can read a tag."""

    DCS = "dcs"  # on the control-room faceplate
    FIELD = "field"  # by a field round (local indicator, valve stem position)
    HIDDEN = "hidden"  # not measured at all (true process values, disturbances)


@dataclass(frozen=True)
class SourceRef:
    """Where a piece of knowledge is written: knowledge-base file and 1-based line."""

    file: str
    line: int | None = None

    def __str__(self) -> str:
        return f"{self.file}:{self.line}" if self.line is not None else self.file


@dataclass(frozen=True)
class Citation:
    """A passage of a reference document that states a piece of knowledge.

    ``section`` is the stable anchor of the section (``{#anchor}`` in the Markdown heading);
    ``excerpt`` the exact sentence; ``line`` the 1-based line in the document where it starts.
    """

    document: str
    section: str
    excerpt: str
    line: int | None = None
    section_title: str | None = None


@dataclass(frozen=True)
class Section:
    """One anchored section of a reference document."""

    anchor: str
    title: str
    level: int
    line: int
    text: str  # the section's own text, up to the next heading


@dataclass(frozen=True)
class Document:
    """A reference document shipped with the base (Markdown with section anchors)."""

    id: str
    title: str
    path: str
    sections: Mapping[str, Section] = field(default_factory=dict)


@dataclass(frozen=True)
class Element:
    """A piece of plant equipment and the tags that belong to it."""

    id: str
    kind: ElementKind
    description: str
    tags: tuple[str, ...] = ()


@dataclass(frozen=True)
class Quantity:
    """A physical quantity of the qualitative model (a node of the causal graph)."""

    id: str
    description: str
    element: str | None = None
    unit: str | None = None


@dataclass(frozen=True)
class Tag:
    """A tag: which quantity it reads, its normal value, tolerance band and limits.

    Values are in ``unit``; ``band`` is the absolute half-width of the normal band used to
    qualify readings (``|value - normal| <= band`` is normal).
    """

    tag: str
    quantity: str
    description: str
    unit: str
    normal: float
    band: float
    span: tuple[float, float]
    observability: Observability = Observability.DCS
    protected: bool = False
    alarm_lo: float | None = None
    alarm_hi: float | None = None
    trip_lo: float | None = None
    trip_hi: float | None = None


@dataclass(frozen=True)
class Controller:
    """A feedback controller: its PV/SV/MV tags and modes."""

    id: str
    pv: str
    sv: str
    mv: str
    action: str  # "reverse": PV up -> MV down; "direct": PV up -> MV up
    modes: tuple[str, ...]
    normal_mode: str
    citations: tuple[Citation, ...] = ()


@dataclass(frozen=True)
class Manipulable:
    """Something an operator may change, with allowed range and maximum change per step.

    Value manipulables (setpoint, output, manual) move ``tag``; a mode manipulable switches
    ``controller``. ``requires_mode`` is the mode ``controller`` must be in for the change to
    be possible (MAN for an output override, AUTO for a set point). ``cost`` ranks
    preferences (a set point is cheaper than overriding a controller).
    """

    id: str
    kind: ManipulableKind
    description: str
    tag: str | None = None
    quantity: str | None = None
    controller: str | None = None
    range: tuple[float, float] | None = None
    max_step: float | None = None
    unit: str | None = None
    requires_mode: str | None = None
    cost: int = 1
    citations: tuple[Citation, ...] = ()
    source: SourceRef | None = None


@dataclass(frozen=True)
class Effect:
    """A quantity moving in a direction (one side of an IF-THEN rule)."""

    quantity: str
    direction: Direction


@dataclass(frozen=True)
class ModeCondition:
    """A rule holds only while ``controller`` is in ``mode``."""

    controller: str
    mode: str


@dataclass(frozen=True)
class Rule:
    """A causal IF-THEN rule: ``cause`` implies ``effect`` while all ``conditions`` hold.

    Rules are symmetric: the rule "pressure up -> flow up" also states "pressure down ->
    flow down". ``sign`` is +1 if cause and effect move together, -1 if opposite.
    """

    id: str
    text: str
    cause: Effect
    effect: Effect
    conditions: tuple[ModeCondition, ...] = ()
    delay: DelayClass = DelayClass.FAST
    citations: tuple[Citation, ...] = ()
    source: SourceRef | None = None

    @property
    def sign(self) -> int:
        return 1 if self.cause.direction == self.effect.direction else -1


@dataclass(frozen=True)
class Symptom:
    """An expected observation of a malfunction."""

    tag: str
    direction: Direction


@dataclass(frozen=True)
class Malfunction:
    """A known malfunction: its root quantity and direction, and what it looks like.

    ``both_directions``: the malfunction can also push the root the other way (then every
    symptom flips). ``prior``: lower is more likely; it breaks ties between diagnoses that
    explain the observations equally well. ``disables``: rules that stop holding while the
    malfunction is present (a stuck valve no longer follows its command). ``holds``: tags whose
    reading the malfunction holds at its last value (a held analyser, a frozen transmitter); a
    reading observed frozen is its symptom even while nothing else moves.
    """

    id: str
    title: str
    description: str
    root: Effect
    both_directions: bool = False
    prior: int = 1
    disables: tuple[str, ...] = ()
    symptoms: tuple[Symptom, ...] = ()
    holds: tuple[str, ...] = ()
    citations: tuple[Citation, ...] = ()
    source: SourceRef | None = None

    def directions(self) -> tuple[Direction, ...]:
        if self.both_directions:
            return (self.root.direction, self.root.direction.opposite())
        return (self.root.direction,)

    def symptoms_for(self, direction: Direction) -> tuple[Symptom, ...]:
        """The expected symptoms when the root moves ``direction``."""
        if direction == self.root.direction:
            return self.symptoms
        return tuple(
            Symptom(
                s.tag, s.direction.opposite() if s.direction != Direction.NORMAL else s.direction
            )
            for s in self.symptoms
        )


@dataclass(frozen=True)
class Actuator:
    """An actuator (format 2): ``element`` moves ``quantity`` within ``limits`` (in the unit of
    ``tag``, the reading that tells where it is); ``controller`` drives it, if any."""

    element: str
    quantity: str
    tag: str | None = None
    controller: str | None = None
    limits: tuple[float, float] | None = None
    tolerance: float = 0.005
    citations: tuple[Citation, ...] = ()


@dataclass(frozen=True)
class EquipmentStatus:
    """The recorded state of a piece of equipment (format 2), with where it is written."""

    element: str
    state: EquipmentState
    note: str = ""
    citations: tuple[Citation, ...] = ()


@dataclass(frozen=True)
class Constraint:
    """A one-sided constraint (format 2): ``tag`` must not move ``must_not``."""

    tag: str
    must_not: Direction
    citations: tuple[Citation, ...] = ()


@dataclass(frozen=True)
class PlannerSettings:
    """Planner defaults a knowledge base may set.

    ``max_path_length``: the longest rule chain (number of rules) followed from a cause or a
    manipulation; ``max_steps``: the longest procedure; ``max_causes``: the most simultaneous
    malfunctions a diagnosis may assume; ``timeout_s``: wall-clock limit per solve call.
    """

    max_path_length: int = 12
    max_steps: int = 4
    max_causes: int = 2
    timeout_s: float = 10.0


@dataclass(frozen=True)
class KnowledgeBase:
    """One plant section's knowledge: elements, tags, manipulables, rules, malfunctions."""

    name: str
    title: str
    version: str
    format_version: int
    paired_simulator: str | None
    path: str
    documents: tuple[Document, ...]
    elements: tuple[Element, ...]
    quantities: tuple[Quantity, ...]
    tags: tuple[Tag, ...]
    controllers: tuple[Controller, ...]
    manipulables: tuple[Manipulable, ...]
    rules: tuple[Rule, ...]
    malfunctions: tuple[Malfunction, ...]
    planner: PlannerSettings = field(default_factory=PlannerSettings)
    description: str = ""
    actuators: tuple[Actuator, ...] = ()
    equipment: tuple[EquipmentStatus, ...] = ()
    constraints: tuple[Constraint, ...] = ()

    @cached_property
    def elements_by_id(self) -> dict[str, Element]:
        return {e.id: e for e in self.elements}

    @cached_property
    def actuator_of_tag(self) -> dict[str, Actuator]:
        """The actuator each tag reads the travel of (a position or a driving output)."""
        return {a.tag: a for a in self.actuators if a.tag is not None}

    def element_quantities(self, element: str) -> tuple[str, ...]:
        """The quantities that stop moving when ``element`` is out of service or locked: its
        actuators' quantities and the quantities the base assigns to it."""
        out = [a.quantity for a in self.actuators if a.element == element]
        out += [q.id for q in self.quantities if q.element == element]
        return tuple(dict.fromkeys(out))

    def element_manipulables(self, element: str) -> tuple[str, ...]:
        """The value manipulables that act on ``element`` itself (its own tags' or quantities')."""
        el = self.elements_by_id.get(element)
        tags = set(el.tags) if el is not None else set()
        quantities = set(self.element_quantities(element))
        return tuple(
            m.id
            for m in self.manipulables
            if m.kind is not ManipulableKind.MODE
            and (m.tag in tags or (m.quantity is not None and m.quantity in quantities))
        )

    @cached_property
    def tags_by_name(self) -> dict[str, Tag]:
        return {t.tag: t for t in self.tags}

    @cached_property
    def tag_of_quantity(self) -> dict[str, str]:
        """The tag that reads each measured quantity (quantities without a tag are absent)."""
        return {t.quantity: t.tag for t in self.tags}

    @cached_property
    def quantities_by_id(self) -> dict[str, Quantity]:
        return {q.id: q for q in self.quantities}

    @cached_property
    def rules_by_id(self) -> dict[str, Rule]:
        return {r.id: r for r in self.rules}

    @cached_property
    def controllers_by_id(self) -> dict[str, Controller]:
        return {c.id: c for c in self.controllers}

    @cached_property
    def manipulables_by_id(self) -> dict[str, Manipulable]:
        return {m.id: m for m in self.manipulables}

    @cached_property
    def malfunctions_by_id(self) -> dict[str, Malfunction]:
        return {m.id: m for m in self.malfunctions}

    def tag(self, name: str) -> Tag:
        """The tag ``name``; KeyError lists the known tags."""
        try:
            return self.tags_by_name[name]
        except KeyError:
            raise KeyError(
                f"unknown tag {name!r}; tags of {self.name}: {', '.join(self.tags_by_name)}"
            ) from None

    def label(self, quantity: str) -> str:
        """The tag of ``quantity`` if it has one, else the quantity id (for messages)."""
        return self.tag_of_quantity.get(quantity, quantity)

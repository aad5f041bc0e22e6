"""The jobs of the reproduction report: what each computes, what it costs, in which order they start."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ballscrew_ros.control.registry import CONTROLLERS
from ballscrew_ros.loop.sim import SCENARIO_DURATIONS
from ballscrew_ros.loop.trajectory import SCENARIOS

"""The laws of the report, in its order (smc, csmc, fsmc)."""
CIRCLE_RADIUS_MM = 1.0
CIRCLE_FREQUENCIES_HZ = (0.5, 1.0, 2.0)
CIRCLE_SETTLE_TURNS = 0.5
"""Run-in before the analysed turn: the circles start on the reference, so half a turn settles them."""

WORK_KINDS = {"near": "near-continuous runs", "offline": "offline 1 kHz runs", "ros": "ROS graphs (§6)",
              "circle": "§7 circles", "backlash": "backlash runs"}  # fmt: skip


@dataclass(frozen=True)
class Settings:
    """What the report runs: ``out`` folder; the ROS graph on the wall clock (``realtime``) or in lockstep, or
    the 1 kHz column offline (``no_ros``); run lengths × ``duration_scale``; the near-continuous rate; ``jobs``
    worker processes; the §7 circles (``circle``) at ``circle_hz``; a progress bar unless ``quiet``."""

    out: Path = Path("report")
    realtime: bool = False
    duration_scale: float = 1.0
    no_ros: bool = False
    near_rate_hz: float = 100_000.0
    jobs: int = 2
    circle: bool = True
    circle_hz: tuple[float, ...] = CIRCLE_FREQUENCIES_HZ
    quiet: bool = False

    def labels(self) -> tuple[str, str]:
        """The near-continuous and networked column labels."""
        net = "offline 1 kHz" if self.no_ros else f"ROS 1 kHz {'realtime' if self.realtime else 'lockstep'}"
        return f"{self.near_rate_hz / 1000:g} kHz offline", net

    def circle_source(self) -> str:
        """Where the §7 circles come from (the circle section's text and its polar plots' titles)."""
        if self.no_ros:
            source = "offline 1 kHz, two independent loops (ballscrew_ros.studies.circle)"
        else:
            mode = "realtime" if self.realtime else "lockstep"
            source = f"ROS graph 1 kHz {mode}, one axis pair /x, /y running every circle, one bag per circle"
        return source + f", run-in {CIRCLE_SETTLE_TURNS:g} turn"


@dataclass(frozen=True)
class Job:
    """One unit of work for a worker: ``kind`` near | offline | ros | circle | backlash; a ``ros`` job and a
    ROS ``circle`` job run every law of ``laws`` through one graph (``controller`` is then empty)."""

    kind: str
    controller: str
    scenario: str = ""
    duration: float = 0.0
    rate_hz: float = 1000.0
    realtime: bool = False
    out_dir: str = ""
    frequencies_hz: tuple[float, ...] = CIRCLE_FREQUENCIES_HZ
    laws: tuple[str, ...] = ()

    @property
    def controllers(self) -> tuple[str, ...]:
        """The laws this job runs."""
        return self.laws or (self.controller,)

    @property
    def cost(self) -> float:
        """Rough wall time alone in ms (for the progress bar and to start the longest jobs first): a lockstep
        graph takes about 0.3 ms per axis-sample (its axes share the CPU), a realtime one its longest axis, per
        law, plus about 3 s to start and stop; a circle job also analyses its six bags per law."""
        laws = len(self.controllers)
        if self.kind == "ros":  # every scenario as its own axis, all at once, one law after the other
            durations = [d * self.duration for d in SCENARIO_DURATIONS.values()]
            return laws * (max(durations) * 1000.0 if self.realtime else sum(durations) * 300.0) + 3000.0
        if self.kind == "backlash":  # measured: a law's 12 runs ≈ 3.3 s, the two pairs of circles ≈ 9 s
            return 9000.0 if self.scenario == "circle" else 3300.0 * self.duration
        if self.kind == "circle":
            turns = [(1.0 + CIRCLE_SETTLE_TURNS) / f for f in self.frequencies_hz]
            if not self.out_dir:
                return laws * 4 * sum(turns) * 50.0
            return laws * (2 * sum(turns) * 1000.0 if self.realtime else 4 * sum(turns) * 300.0 + 4000.0) + 3000.0
        per_step = 1.0 if self.kind == "near" else 0.05
        return self.duration * self.rate_hz * per_step * 0.01 + 50.0

    @property
    def graph(self) -> bool:
        """Whether the job runs ROS graphs (latency-bound) rather than offline loops (CPU-bound)."""
        return self.kind == "ros" or (self.kind == "circle" and bool(self.out_dir))


def jobs_for(settings: Settings) -> list[Job]:
    """Every job of the report, in the order they are started: longest first, alternating latency-bound ROS
    graphs with CPU-bound offline runs so they overlap."""
    bags = str((settings.out / "bags").resolve())
    jobs = []
    for c in CONTROLLERS:
        for s in SCENARIOS:
            d = SCENARIO_DURATIONS[s] * settings.duration_scale
            jobs.append(Job("near", c, s, d, settings.near_rate_hz))
            if settings.no_ros:
                jobs.append(Job("offline", c, s, d, 1000.0))
        if settings.circle and settings.no_ros:
            jobs.append(Job("circle", c, rate_hz=1000.0, frequencies_hz=settings.circle_hz))
    laws = tuple(CONTROLLERS)
    if not settings.no_ros:  # one graph for every law, one session each; duration = the scale of the scenarios'
        jobs.append(Job("ros", "", "", settings.duration_scale, 1000.0, settings.realtime, bags, laws=laws))
        if settings.circle:
            jobs.append(Job("circle", "", rate_hz=1000.0, frequencies_hz=settings.circle_hz, out_dir=bags,
                            realtime=settings.realtime, laws=laws))  # fmt: skip
    jobs += [Job("backlash", c, duration=settings.duration_scale) for c in CONTROLLERS]
    if settings.circle:
        jobs.append(Job("backlash", "smc", "circle"))
    ros = sorted((j for j in jobs if j.graph), key=lambda j: -j.cost)
    cpu = sorted((j for j in jobs if not j.graph), key=lambda j: -j.cost)
    out = []
    for i in range(max(len(ros), len(cpu))):
        out += ros[i : i + 1] + cpu[i : i + 1]
    return out

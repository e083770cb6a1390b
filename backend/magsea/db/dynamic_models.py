"""ORM models of the dynamic bench: experiment runs and every frame of each run.

Frames keep the board's raw values (encoder counts, load-cell counts, currents in mA,
flags, sequence number and board clock); SI values follow from the scales the board
stated in its handshake, stored with the run (``board``). A long run's frames are moved
after the run into a Parquet file (``frames_path``, relative to the data directory) and
its rows deleted; :mod:`magsea.db.dynamic_repo` reads either transparently.
"""

from __future__ import annotations

import datetime as dt
from typing import Any

from sqlalchemy import BigInteger, Float, ForeignKey, Index, Integer, String, Text
from sqlalchemy.orm import Mapped, mapped_column

from magsea.db.base import Base, JSONType, TimestampMixin, UTCDateTime

#: Run states: running, then done (every sample played), stopped (by the user),
#: tripped (a safety limit, see ``trip_reason``) or failed (the link broke).
RUN_STATUSES = ("running", "done", "stopped", "tripped", "failed")


class DynamicRun(TimestampMixin, Base):
    """One experiment on the dynamic bench: what was asked, what the board did."""

    __tablename__ = "dynamic_runs"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200), default="")
    status: Mapped[str] = mapped_column(String(10), default="running")
    #: current | torque | open_loop (the set-point's unit: A, Nm, V).
    mode: Mapped[str] = mapped_column(String(10))
    port: Mapped[str] = mapped_column(String(300), default="")
    #: The board's handshake (versions, rate, sensor scales) and the host's gear ratio.
    board: Mapped[dict[str, Any]] = mapped_column(JSONType, default=dict)
    #: The set-point signal as asked (``core.excitation`` dict form, or given samples).
    excitation: Mapped[dict[str, Any]] = mapped_column(JSONType, default=dict)
    #: The output: ``{"kind": "locked"}`` or driven by the output motor (velocity chirp).
    output: Mapped[dict[str, Any]] = mapped_column(JSONType, default=dict)
    rate_hz: Mapped[int] = mapped_column(Integer)
    n_samples: Mapped[int] = mapped_column(Integer)
    limits: Mapped[dict[str, Any]] = mapped_column(JSONType, default=dict)
    #: The on-board controller uploaded for the run (``core.controller_step`` JSON).
    controller: Mapped[dict[str, Any] | None] = mapped_column(JSONType, default=None)
    #: The emulator's true plant (None on hardware).
    truth: Mapped[dict[str, Any] | None] = mapped_column(JSONType, default=None)
    frames_received: Mapped[int] = mapped_column(Integer, default=0)
    frames_lost: Mapped[int] = mapped_column(Integer, default=0)
    frames_stored: Mapped[int] = mapped_column(Integer, default=0)
    bad_packets: Mapped[int] = mapped_column(Integer, default=0)
    underruns: Mapped[int] = mapped_column(Integer, default=0)
    trip_reason: Mapped[str | None] = mapped_column(String(40), default=None)
    message: Mapped[str] = mapped_column(Text, default="")
    started_at: Mapped[dt.datetime | None] = mapped_column(UTCDateTime(), default=None)
    finished_at: Mapped[dt.datetime | None] = mapped_column(UTCDateTime(), default=None)
    #: Parquet file of the frames (relative to the data directory) once moved there.
    frames_path: Mapped[str | None] = mapped_column(String(500), default=None)


class DynamicFrame(Base):
    """One board frame of a run (raw values as the board sent them)."""

    __tablename__ = "dynamic_frames"
    __table_args__ = (Index("ix_dynamic_frames_run_sample", "run_id", "sample", unique=True),)

    id: Mapped[int] = mapped_column(BigInteger().with_variant(Integer, "sqlite"), primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("dynamic_runs.id", ondelete="CASCADE"))
    #: Sample index in the run (0 = the first set-point).
    sample: Mapped[int] = mapped_column(Integer)
    seq: Mapped[int] = mapped_column(BigInteger)
    #: Board clock in microseconds, unwrapped (the board's counter wraps at 2^32).
    t_us: Mapped[int] = mapped_column(BigInteger)
    motor_counts: Mapped[int] = mapped_column(Integer)
    output_counts: Mapped[int] = mapped_column(Integer)
    load_counts: Mapped[int] = mapped_column(Integer)
    setpoint: Mapped[float] = mapped_column(Float)
    current_cmd_ma: Mapped[int] = mapped_column(Integer)
    current_ma: Mapped[int] = mapped_column(Integer)
    flags: Mapped[int] = mapped_column(Integer)
    received_at_s: Mapped[float] = mapped_column(Float)

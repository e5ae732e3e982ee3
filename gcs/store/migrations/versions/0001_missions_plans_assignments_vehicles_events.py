"""Missions, plans, assignments, vehicles and the event log (issue 5).

Revision ID: 0001
Revises:
Create Date: 2026-12-13
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None


def _mission_fk() -> sa.ForeignKey:
    return sa.ForeignKey("missions.id", ondelete="CASCADE")


def upgrade() -> None:
    op.create_table(
        "missions",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("status", sa.String(20), nullable=False),
        sa.Column("scenario", sa.JSON, nullable=True),
        sa.Column("options", sa.JSON, nullable=True),
        sa.Column("error", sa.Text, nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("updated_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("started_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("ended_at", sa.DateTime(timezone=True), nullable=True),
    )
    op.create_index("ix_missions_status", "missions", ["status"])
    op.create_table(
        "plans",
        sa.Column("mission_id", sa.Integer, _mission_fk(), primary_key=True),
        sa.Column("plan", sa.JSON, nullable=True),
        sa.Column("geojson", sa.JSON, nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
    )
    op.create_table(
        "assignments",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("mission_id", sa.Integer, _mission_fk(), nullable=False),
        sa.Column("uav", sa.String(50), nullable=False),
        sa.Column("system", sa.Integer, nullable=True),
        sa.Column("flavour", sa.String(20), nullable=True),
        sa.Column("state", sa.String(20), nullable=False),
        sa.Column("sent", sa.Integer, nullable=False),
        sa.Column("total", sa.Integer, nullable=False),
        sa.Column("error", sa.Text, nullable=True),
        sa.Column("progress", sa.JSON, nullable=True),
        sa.Column("updated_at", sa.DateTime(timezone=True), nullable=False),
        sa.UniqueConstraint("mission_id", "uav", name="uq_assignments_mission_uav"),
    )
    op.create_index("ix_assignments_mission_id", "assignments", ["mission_id"])
    op.create_index("ix_assignments_system", "assignments", ["system"])
    op.create_table(
        "vehicles",
        sa.Column("system", sa.Integer, primary_key=True, autoincrement=False),
        sa.Column("flavour", sa.String(20), nullable=True),
        sa.Column("first_seen", sa.DateTime(timezone=True), nullable=False),
        sa.Column("last_seen", sa.DateTime(timezone=True), nullable=False),
        sa.Column("last_state", sa.JSON, nullable=True),
    )
    op.create_table(
        "events",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("time", sa.DateTime(timezone=True), nullable=False),
        sa.Column("kind", sa.String(50), nullable=False),
        sa.Column("system", sa.Integer, nullable=True),
        sa.Column("mission_id", sa.Integer, nullable=True),  # no FK: events outlive missions
        sa.Column("detail", sa.JSON, nullable=True),
        sqlite_autoincrement=True,
    )
    op.create_index("ix_events_kind", "events", ["kind"])
    op.create_index("ix_events_mission_id", "events", ["mission_id"])


def downgrade() -> None:
    for table in ("events", "vehicles", "assignments", "plans", "missions"):
        op.drop_table(table)

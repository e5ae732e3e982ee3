"""Captures (camera images reported by the vehicles) and findings (defects) (issue 6).

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-13
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def _mission_fk() -> sa.ForeignKey:
    return sa.ForeignKey("missions.id", ondelete="CASCADE")


def upgrade() -> None:
    op.create_table(
        "captures",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("mission_id", sa.Integer, _mission_fk(), nullable=False),
        sa.Column("system", sa.Integer, nullable=False),
        sa.Column("uav", sa.String(50), nullable=True),
        sa.Column("image_index", sa.Integer, nullable=False),
        sa.Column("time_boot_ms", sa.BigInteger, nullable=True),
        sa.Column("time_utc", sa.BigInteger, nullable=True),
        sa.Column("lat", sa.Float, nullable=True),
        sa.Column("lon", sa.Float, nullable=True),
        sa.Column("alt", sa.Float, nullable=True),
        sa.Column("relative_alt", sa.Float, nullable=True),
        sa.Column("q", sa.JSON, nullable=True),
        sa.Column("file_url", sa.Text, nullable=True),
        sa.Column("file_path", sa.Text, nullable=True),
        sa.Column("region", sa.String(200), nullable=True),
        sa.Column("mission_item", sa.Integer, nullable=True),
        sa.Column("state", sa.String(20), nullable=False),
        sa.Column("error", sa.Text, nullable=True),
        sa.Column("footprint", sa.JSON, nullable=True),
        sa.Column("analysis", sa.JSON, nullable=True),
        sa.Column("updated_at", sa.DateTime(timezone=True), nullable=False),
        sa.UniqueConstraint(
            "system", "mission_id", "image_index", name="uq_captures_system_mission_index"
        ),
    )
    op.create_index("ix_captures_mission_id", "captures", ["mission_id"])
    op.create_table(
        "findings",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("mission_id", sa.Integer, _mission_fk(), nullable=False),
        sa.Column("kind", sa.String(50), nullable=False),
        sa.Column("lat", sa.Float, nullable=True),
        sa.Column("lon", sa.Float, nullable=True),
        sa.Column("delta_t_k", sa.Float, nullable=True),
        sa.Column("area_m2", sa.Float, nullable=True),
        sa.Column("region", sa.String(200), nullable=True),
        sa.Column("captures", sa.JSON, nullable=True),
        sa.Column("detail", sa.JSON, nullable=True),
    )
    op.create_index("ix_findings_mission_id", "findings", ["mission_id"])


def downgrade() -> None:
    op.drop_table("findings")
    op.drop_table("captures")

"""The first schema: runs, their results and their devices.

Revision ID: 0001
Revises:
"""

import sqlalchemy as sa
from alembic import op

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "runs",
        sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
        sa.Column("utc", sa.String(32), nullable=False),
        sa.Column("kind", sa.String(32), nullable=False),
        sa.Column("command", sa.Text, nullable=False),
        sa.Column("robot", sa.String(200)),
        sa.Column("robot_serial", sa.String(200)),
        sa.Column("instrument_id", sa.String(200)),
        sa.Column("mode", sa.String(16), nullable=False),
        sa.Column("verdict", sa.String(16)),
        sa.Column("exit_code", sa.Integer),
        sa.Column("rcmcal_version", sa.String(40), nullable=False),
        sa.Column("provenance", sa.JSON, nullable=False),
    )
    op.create_index("ix_runs_utc", "runs", ["utc"])
    op.create_index("ix_runs_robot", "runs", ["robot"])
    op.create_index("ix_runs_instrument_id", "runs", ["instrument_id"])
    op.create_table(
        "results",
        sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
        sa.Column(
            "run_id", sa.Integer, sa.ForeignKey("runs.id", ondelete="CASCADE"), nullable=False
        ),
        sa.Column("plane", sa.String(64)),
        sa.Column("position_error_mm", sa.Float),
        sa.Column("deviation_deg", sa.Float),
        sa.Column("position_uncertainty_mm", sa.Float),
        sa.Column("deviation_uncertainty_deg", sa.Float),
        sa.Column("uncertainty_kind", sa.String(32)),
        sa.Column("tolerance_mm", sa.Float),
        sa.Column("tolerance_deg", sa.Float),
        sa.Column("quantities", sa.JSON),
    )
    op.create_index("ix_results_run_id", "results", ["run_id"])
    op.create_table(
        "devices",
        sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
        sa.Column(
            "run_id", sa.Integer, sa.ForeignKey("runs.id", ondelete="CASCADE"), nullable=False
        ),
        sa.Column("role", sa.String(64), nullable=False),
        sa.Column("driver", sa.String(200)),
        sa.Column("label", sa.String(400)),
        sa.Column("serial", sa.String(200)),
    )
    op.create_index("ix_devices_run_id", "devices", ["run_id"])


def downgrade() -> None:
    op.drop_table("devices")
    op.drop_table("results")
    op.drop_table("runs")

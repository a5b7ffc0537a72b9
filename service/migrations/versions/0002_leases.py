"""Leases of running procedures: when the claim lapses, the last heartbeat, the owner.

Revision ID: 0002
Revises: 0001
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def upgrade() -> None:
    # nullable columns: added in place on SQLite too; a running row left by an older release
    # has no lease, which counts as expired (it is requeued at the next start-up)
    op.add_column(
        "procedures", sa.Column("lease_expires_at", sa.DateTime(timezone=True), nullable=True)
    )
    op.add_column(
        "procedures", sa.Column("heartbeat_at", sa.DateTime(timezone=True), nullable=True)
    )
    op.add_column("procedures", sa.Column("owner", sa.String(128), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("procedures") as batch:
        batch.drop_column("owner")
        batch.drop_column("heartbeat_at")
        batch.drop_column("lease_expires_at")

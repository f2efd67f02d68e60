"""formation_v0 is retired: formation_v1 replaced it (solid obstacles and walls, robot contacts,
harm metrics; see ``swarm_env.env.FormationEnv``'s Version History). Importing it raises, as
PettingZoo does for an environment's old versions, so that no result is produced silently on
changed physics."""

from __future__ import annotations

raise ImportError(
    "swarm_env.formation_v0 is retired: use `from swarm_env import formation_v1` (obstacles and walls "
    "are solid since v1; see FormationEnv's Version History)"
)

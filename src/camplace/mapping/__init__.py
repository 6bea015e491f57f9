"""Trials -> shapes that hide markers -> counts on the lab's surfaces (the occlusion map)."""

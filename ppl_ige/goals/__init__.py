"""Goal inference: one generative program over any scene of goals (placeholder)."""

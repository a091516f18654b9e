"""Model-side code the families share: scene files, and the goal-inference command helpers."""

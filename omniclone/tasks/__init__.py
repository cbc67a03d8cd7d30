"""Task scenes' jobs: the scripted operator (plan, closed-loop realisation) that records pick-and-place
demonstrations, and the episodes and evaluations that score them with the scenes' success rule."""

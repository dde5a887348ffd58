"""The interactive viewer (`dlac view`): a glfw window (window.py) over a ViewerState
(state.py: the problems, the active parameter, handles, undo, the live design map), the
re-solve of a drag on the fastest warm backend (solver.py), scripted input (script.py) and the
offscreen frame loop the bench times (interactive.py).  It draws with explorer.figure."""

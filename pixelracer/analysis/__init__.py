"""The analysis layer: what happens to laps after they are driven.

The top of the layer chain (sim -> render -> env -> agent -> train -> analysis): it may use every
layer below it, and none of them imports it. `pixelracer.analysis.lapstore` keeps every lap
(evaluations, the built-in AI, the reference, people) in one SQLite file, with the leaderboard
`pixelracer laps` prints.
"""

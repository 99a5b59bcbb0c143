"""The analysis layer: what happens to laps after they are driven.

The top of the layer chain (sim -> render -> env -> agent -> train -> analysis): it may use every
layer below it, and none of them imports it. `pixelracer.analysis.lapstore` keeps every lap
(evaluations, the built-in AI, the reference, people) in one SQLite file, with the leaderboard
`pixelracer laps` prints.

- `evaluate`: batched flying laps, K cars of one driver at once in a vector env (`pixelracer eval`);
- `checkpoint_eval`: checkpoints' laps pooled, compared with the reference and built-in AI, stored, plotted;
- `lapstats`: min, mean, median, std, IQR, share faster than a reference, one-sided Wilcoxon test, the plot;
- `curves`: training curves over seeds with a 95 % confidence band (`pixelracer curves`);
- `gradcam`: Guided Grad-CAM (Captum) of a vision policy at track positions, image strips (`pixelracer gradcam`);
- `perturb`: the perturbation study, observation wrappers and other conditions and cars (`pixelracer perturb`).
- `ablate`: ablation studies, the paper's conditions as variants x seeds, resumable, on Ray, the figure (`pixelracer ablate`);
- `compare`: two or more drivers' laps: lines, zoomed sections, time gap, speed traces, time won and lost (`pixelracer compare`).
"""

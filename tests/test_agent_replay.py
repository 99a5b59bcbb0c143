"""The replay: one stored copy per observation, n-step windows across episode ends, memory checks."""
import numpy as np
import pytest

from pixelracer.agent.replay import (SequenceReplay, TransitionChunk, capacity_for_budget, check_fits,
                                     paper_replay_gb, slot_bytes)

IMG = {"image": ((8, 8, 3), np.uint8), "proprio": ((3,), np.float32)}
VEC = {"proprio": ((3,), np.float32)}


def _chunks(episodes, n_envs, steps, term_at=(), seed=0):
    """Synthetic streams: proprio = (env, episode, step in episode); reward = 1 + step; episodes of length
    `episodes[e]` for env e, ending by termination at the episode indices in term_at, else truncation."""
    ep = np.zeros(n_envs, int)
    t_in = np.zeros(n_envs, int)
    out = []
    for c0 in range(0, steps, 4):
        T = min(4, steps - c0)
        obs = {"proprio": np.zeros((T, n_envs, 3), np.float32), "image": np.zeros((T, n_envs, 8, 8, 3), np.uint8)}
        act = np.zeros((T, n_envs, 2), np.float32)
        rew = np.zeros((T, n_envs), np.float32)
        term = np.zeros((T, n_envs), bool)
        trunc = np.zeros((T, n_envs), bool)
        fin, fidx = {"proprio": [], "image": []}, []
        for t in range(T):
            for e in range(n_envs):
                obs["proprio"][t, e] = (e, ep[e], t_in[e])
                obs["image"][t, e] = (t_in[e] + 10 * ep[e]) % 256
                rew[t, e] = 1 + t_in[e]
                act[t, e] = (t_in[e], ep[e])
                t_in[e] += 1
                if t_in[e] == episodes[e]:
                    if ep[e] in term_at:
                        term[t, e] = True
                    else:
                        trunc[t, e] = True
                    fin["proprio"].append(np.array((e, ep[e], t_in[e]), np.float32))
                    fin["image"].append(np.full((8, 8, 3), (t_in[e] + 10 * ep[e]) % 256, np.uint8))
                    fidx.append((t, e))
                    ep[e] += 1
                    t_in[e] = 0
        out.append(TransitionChunk(obs=obs, action=act, reward=rew, terminated=term, truncated=trunc,
                                   final_obs={k: np.array(v).reshape(-1, *obs[k].shape[2:]) for k, v in fin.items()},
                                   final_index=np.array(fidx, int).reshape(-1, 2), stream_ids=np.arange(n_envs),
                                   fresh=(c0 == 0)))
    return out


def test_images_are_stored_once_as_uint8():
    rb = SequenceReplay(4, IMG, capacity=400, n_step=3, gamma=0.5, seed=0)
    assert rb.obs["image"].dtype == np.uint8
    assert rb.obs["image"].nbytes == rb.capacity * 8 * 8 * 3       # one image per slot, no next-obs copy
    assert set(rb.obs) == {"image", "proprio"} and not hasattr(rb, "next_obs")
    assert rb.nbytes() == rb.capacity * slot_bytes(IMG)
    for ch in _chunks([5, 6, 7, 50], 4, 40):
        rb.add_chunk(ch)
    b = rb.sample(64)
    assert b["obs"]["image"].dtype == np.uint8 and b["next_obs"]["image"].shape == (64, 8, 8, 3)
    # the next image is the image stored in the slot that follows (obs and next_obs share storage)
    assert np.array_equal(b["next_obs"]["image"][:, 0, 0, 0], (b["next_obs"]["proprio"][:, 2] + 10 * b["next_obs"]["proprio"][:, 1]) % 256)


@pytest.mark.parametrize("term_at", [(), (0, 2), (1,)])
def test_n_step_windows_across_episode_boundaries(term_at):
    gamma, n = 0.5, 3
    lens = [2, 4, 5, 9]
    rb = SequenceReplay(4, IMG, capacity=4000, n_step=n, gamma=gamma, seed=1)
    for ch in _chunks(lens, 4, 60, term_at=term_at):
        rb.add_chunk(ch)
    b = rb.sample(2000)
    for k in range(2000):
        e, ep, t = b["obs"]["proprio"][k]
        e, ep, t = int(e), int(ep), int(t)
        length = lens[e]
        m = min(n, length - t)
        want_R = sum(gamma ** j * (1 + t + j) for j in range(m))
        ended = t + m == length
        terminated = ended and ep in term_at
        assert b["steps"][k] == m
        assert np.isclose(b["returns"][k], want_R)
        assert np.isclose(b["discount"][k], 0.0 if terminated else gamma ** m)
        # the bootstrap observation: m steps later in the same episode (the final obs when it ended)
        assert tuple(b["next_obs"]["proprio"][k]) == (e, ep, t + m)
        assert tuple(b["action"][k]) == (t, ep)


def test_n_step_windows_stop_before_an_off_policy_action(tmp_path):
    """A probe's action (TransitionChunk.off_policy) at episode step 10: the windows of steps 4-9 stop
    before it and bootstrap from its state; step 10's own window and the others are unchanged, and
    the flags survive save and load."""
    gamma, n, probe = 0.5, 7, 10
    chunks = _chunks([100], 1, 40)
    for c, ch in enumerate(chunks):
        ch.off_policy = np.zeros(ch.reward.shape, bool)
        if c * 4 <= probe < c * 4 + 4:
            ch.off_policy[probe - 4 * c, 0] = True
    rb = SequenceReplay(1, VEC, capacity=400, n_step=n, gamma=gamma, seed=2)
    for ch in chunks:
        rb.add_chunk(ch)
    rb.save(str(tmp_path / "r.npz"))
    loaded = SequenceReplay(1, VEC, capacity=400, n_step=n, gamma=gamma, seed=2)
    loaded.load(str(tmp_path / "r.npz"))
    assert np.array_equal(loaded.off_policy, rb.off_policy) and rb.off_policy.sum() == 1
    b = rb.sample(500)
    for k in range(500):
        t = int(b["obs"]["proprio"][k][2])
        m = probe - t if t < probe <= t + n - 1 else n
        assert b["steps"][k] == m, (t, b["steps"][k])
        assert np.isclose(b["returns"][k], sum(gamma ** j * (1 + t + j) for j in range(m)))
        assert np.isclose(b["discount"][k], gamma ** m)
        assert int(b["next_obs"]["proprio"][k][2]) == t + m
    assert {int(t) for t in b["obs"]["proprio"][:, 2]} >= set(range(probe - n + 1, probe + 1))


def test_ring_overwrites_oldest_and_never_samples_incomplete_windows():
    rb = SequenceReplay(2, VEC, capacity=40, n_step=3, gamma=0.9, seed=2)   # 20 slots per stream
    for ch in _chunks([1000, 1000], 2, 100):
        rb.add_chunk(ch)
    b = rb.sample(500)
    t = b["obs"]["proprio"][:, 2]
    assert t.min() >= 100 - 20 and t.max() <= 100 - 1 - 3      # only the last 20 slots, full windows
    assert len(rb) == 2 * (20 - 3)


def test_a_fresh_chunk_cuts_the_stream():
    rb = SequenceReplay(1, VEC, capacity=200, n_step=3, gamma=0.5, seed=3)
    for ch in _chunks([100], 1, 8):
        rb.add_chunk(ch)
    for ch in _chunks([100], 1, 8):           # a collector restart: starts again at step 0, fresh
        rb.add_chunk(ch)
    b = rb.sample(1000)
    t, nt = b["obs"]["proprio"][:, 2], b["next_obs"]["proprio"][:, 2]
    # no window from the first run reaches into the second: bootstraps stay in the first run
    first = b["steps"] > 0
    assert np.all((nt > t) & first)
    cut = t + b["steps"] == 7                # the old last slot (step 7) became a final observation
    assert np.all(b["discount"][cut] > 0)


def test_memory_budget_and_clear_error():
    paper = {"image": ((64, 64, 3), np.uint8), "proprio": ((17,), np.float32), "course": ((531,), np.float32)}
    assert abs(paper_replay_gb() - 30.72) < 0.01
    cap = capacity_for_budget(2.0, paper)
    assert cap == int(2e9 // slot_bytes(paper)) and 100_000 < cap < 200_000
    with pytest.raises(MemoryError, match=r"2,500,000 transitions needs 36\.\d GB \(30\.7 GB of it images\)"):
        check_fits(2_500_000, paper, available=int(24e9))
    assert check_fits(cap, paper, available=int(24e9)) == cap * slot_bytes(paper)
    with pytest.raises(ValueError):
        capacity_for_budget(0, paper)


def test_replay_refuses_before_allocating(monkeypatch):
    import pixelracer.agent.replay as R
    monkeypatch.setattr(R, "available_ram_bytes", lambda: int(1e9))
    paper = {"image": ((64, 64, 3), np.uint8)}
    with pytest.raises(MemoryError, match="available"):
        SequenceReplay(16, paper, capacity=2_500_000)


def test_save_and_load(tmp_path):
    rb = SequenceReplay(2, VEC, capacity=100, n_step=3, gamma=0.5, seed=0)
    for ch in _chunks([7, 9], 2, 20):
        rb.add_chunk(ch)
    rb.save(str(tmp_path / "r.npz"))
    rb2 = SequenceReplay(2, VEC, capacity=100, n_step=3, gamma=0.5, seed=0)
    rb2.load(str(tmp_path / "r.npz"))
    assert np.array_equal(rb.count, rb2.count) and np.array_equal(rb.obs["proprio"], rb2.obs["proprio"])
    assert len(rb2) > 0

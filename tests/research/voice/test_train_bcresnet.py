"""train_bcresnet's pieces: the network's shapes and ONNX parity, SpecAugment, the back-end's
decision rule and the calibration's threshold rule (synthetic numbers, no training)."""
import numpy as np
import pytest

torch = pytest.importorskip("torch")

from research.voice._bcresnet import BCResNet  # noqa: E402
from research.voice.train_bcresnet import calibrate, classes_of, decisions, spec_augment  # noqa: E402


def test_network_maps_logmels_to_class_logits_and_exports_the_same_numbers(tmp_path):
    import warnings

    from brave_sim.voice._onnx import cpu_session

    torch.manual_seed(0)
    net = BCResNet(20, 1.0).eval()
    x = torch.randn(3, 40, 98)
    assert net(x).shape == (3, 20) and net.features(x).shape == (3, 32)
    assert sum(p.numel() for p in net.parameters()) < 15_000      # BC-ResNet-1 class
    warnings.filterwarnings("ignore")
    torch.onnx.export(net, (x[:1],), str(tmp_path / "n.onnx"), dynamo=False, input_names=["logmel"],
                      output_names=["probs"], opset_version=17, dynamic_axes={"logmel": {0: "batch"}})
    got = cpu_session(tmp_path / "n.onnx").run(None, {"logmel": x.numpy()})[0]
    np.testing.assert_allclose(got, net(x).detach().numpy(), atol=1e-4)


def test_spec_augment_masks_bands_and_frames_with_the_mean():
    x = torch.arange(2 * 40 * 98, dtype=torch.float32).reshape(2, 40, 98)
    y = spec_augment(x, np.random.default_rng(1), max_f=7, max_t=12)
    changed = (y != x)
    assert changed.any() and changed.float().mean() < 0.5
    assert torch.allclose(y[changed], x.mean(dim=(1, 2), keepdim=True).expand_as(x)[changed])


def test_decisions_reject_unknown_silence_low_softmax_and_vad_stops():
    classes = ["go", "no", "_unknown_", "_silence_"]
    p = np.array([[0.9, 0.05, 0.03, 0.02], [0.4, 0.3, 0.2, 0.1], [0.1, 0.1, 0.7, 0.1], [0.1, 0.0, 0.1, 0.8],
                  [0.95, 0.05, 0.0, 0.0]])
    ok = np.array([True, True, True, True, False])
    assert decisions(p, ok, classes, 0.5).tolist() == [0, -1, -1, -1, -1]


def test_calibration_picks_the_lowest_threshold_within_both_budgets():
    classes = classes_of()
    n_cls = len(classes)
    go, unk, sil = classes.index("go"), classes.index("_unknown_"), classes.index("_silence_")

    def row(k, conf):
        r = np.full(n_cls, (1 - conf) / (n_cls - 1))
        r[k] = conf
        return r
    # 10 command words at 0.9; 100 other-speech clips, two of them taken for `go` at 0.6 and 0.8
    p = [row(go, 0.9)] * 10 + [row(go, 0.6), row(go, 0.8)] + [row(unk, 0.9)] * 98 + [row(sil, 0.9)] * 50
    y = [go] * 10 + [unk] * 100 + [sil] * 50
    feats = {"yva": np.array(y), "va_ok": np.ones(len(y), bool),
             "va_group": np.array(["st:a"] * 110 + ["noise:x"] * 50)}
    cal = calibrate(np.array(p), feats, classes, 0.01)
    assert 0.6 < cal["chosen"]["threshold"] <= 0.805       # lets one of 100 through: 1 %, not 2 %
    assert cal["chosen"]["fa_unknown"] == pytest.approx(0.01) and cal["chosen"]["right"] == 1.0


def test_a_stopped_run_resumes_from_its_checkpoint_to_the_same_weights(tmp_path, monkeypatch, capsys):
    from research.voice.train_bcresnet import train_net

    rng = np.random.default_rng(0)
    n_cls = len(classes_of())
    feats = {"xtr": rng.standard_normal((2, 24, 40, 98)).astype(np.float16),
             "ytr": rng.integers(0, n_cls, 24), "xva": rng.standard_normal((6, 40, 98)).astype(np.float16),
             "yva": rng.integers(0, n_cls, 6)}
    straight = train_net(feats, 3, 0.5, 0, batch=8)
    ckpt = tmp_path / "run.ckpt"
    real_save, saves = torch.save, []

    def killed_while_saving_epoch_2(obj, path, *a, **k):     # the run dies after epoch 1's checkpoint
        saves.append(path)
        if len(saves) == 2:
            raise KeyboardInterrupt
        real_save(obj, path, *a, **k)
    monkeypatch.setattr(torch, "save", killed_while_saving_epoch_2)
    with pytest.raises(KeyboardInterrupt):
        train_net(feats, 3, 0.5, 0, batch=8, checkpoint=ckpt)
    monkeypatch.setattr(torch, "save", real_save)
    assert torch.load(ckpt, weights_only=False)["epoch"] == 1
    resumed = train_net(feats, 3, 0.5, 0, batch=8, checkpoint=ckpt)
    assert "resumed after epoch 1" in capsys.readouterr().out
    for k, v in straight.state_dict().items():
        torch.testing.assert_close(resumed.state_dict()[k], v)

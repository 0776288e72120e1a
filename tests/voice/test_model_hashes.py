"""Every check of a file against its recorded sha256 in brave_sim is hashing.check_sha256: one
rule, one sentence, whichever model, profile or bundle it guards."""
import ast
import json
import shutil
from pathlib import Path

import pytest

from brave_sim.errors import BraveError
from brave_sim.hashing import check_sha256, file_sha256

ROOT = Path(__file__).resolve().parents[2] / "brave_sim"
SENTENCE = "was altered: it does not match the hash it was recorded with"


def test_check_sha256_passes_a_match_and_refuses_the_rest(tmp_path):
    f = tmp_path / "w.bin"
    f.write_bytes(b"weights")
    check_sha256(f, file_sha256(f), "the weights")
    with pytest.raises(BraveError, match=f"the weights \\({f}\\) {SENTENCE}; restore it or retrain"):
        check_sha256(f, "0" * 64, "the weights")
    with pytest.raises(BraveError, match=SENTENCE):
        check_sha256(f, None, "the weights")   # no hash recorded: never taken on trust
    with pytest.raises(BraveError, match="is missing; enrol again"):
        check_sha256(tmp_path / "absent", file_sha256(f), "the weights", fix="enrol again")


def test_no_module_compares_a_file_hash_itself():
    """A comparison with file_sha256(...) anywhere but hashing.py is a second copy of the check."""
    found = []
    for path in ROOT.rglob("*.py"):
        if path.name == "hashing.py" and path.parent == ROOT:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Compare):
                for side in [node.left, *node.comparators]:
                    f = side.func if isinstance(side, ast.Call) else None
                    name = getattr(f, "id", None) or getattr(f, "attr", None)
                    if name in ("file_sha256", "hexdigest"):
                        found.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert found == []


def test_the_voice_models_refuse_a_changed_file_with_the_one_sentence(tmp_path):
    from brave_sim.voice.recognizers.embed_head import EMBED_DIR, WEIGHTS_FILE, EmbedHead
    from brave_sim.voice.recognizers.fusion_embed import FUSION_EMBED_DIR, NETS_FILE, EmbedKwsFusion

    head = tmp_path / "embed"
    shutil.copytree(EMBED_DIR, head)
    (head / WEIGHTS_FILE).write_bytes((head / WEIGHTS_FILE).read_bytes()[:-1] + b"\1")
    with pytest.raises(BraveError, match=SENTENCE):
        EmbedHead(head)
    with pytest.raises(BraveError, match=SENTENCE):   # fusion-embed beside a changed head
        EmbedKwsFusion(embed_dir=head)
    nets = tmp_path / "fusion_embed"
    shutil.copytree(FUSION_EMBED_DIR, nets)
    (nets / NETS_FILE).write_bytes((nets / NETS_FILE).read_bytes()[:-1] + b"\1")
    with pytest.raises(BraveError, match=SENTENCE):
        EmbedKwsFusion(model_dir=nets)


def test_a_profile_with_changed_embeddings_is_refused_with_the_one_sentence(tmp_path):
    import numpy as np

    from brave_sim.voice.profile import VoiceProfile, load_profile, save_profile

    folder = tmp_path / "p"
    save_profile(VoiceProfile({"elbow": ("dof", "elbow")}, np.ones((1, 16, 96), np.float32), ["elbow"], []), folder)
    load_profile(folder)
    meta = json.loads((folder / "profile.json").read_text())
    blob = folder / meta["embeddings_file"]
    blob.write_bytes(blob.read_bytes()[:-1] + b"\1")
    with pytest.raises(BraveError, match=f"damaged: its embeddings file .* {SENTENCE}"):
        load_profile(folder)

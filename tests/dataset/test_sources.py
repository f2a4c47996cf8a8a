"""Source rules: subjects, trials, held-out splits, licences from a folder, categories from names."""

from __future__ import annotations

from embodied_pose.dataset.sources import KNOWN_SOURCES, category_from_text, hashed_split, source_info


def test_known_sources_name_subjects_and_hold_some_out():
    cmu = KNOWN_SOURCES["cmu"]
    assert cmu.subject_of("07_03") == "cmu07" and cmu.trial_of("07_03") == "cmu07_03"
    assert cmu.split_of("cmu07") == "train" and cmu.split_of("cmu03") == "test"
    assert cmu.split_of("cmu02") == "train"
    hdm = KNOWN_SOURCES["hdm05"]
    assert hdm.subject_of("HDM_bd_squat1Reps_001_120") == "hdm05_bd"
    assert [hdm.split_of(f"hdm05_{a}") for a in ("bd", "bk", "dg", "mm", "tr")] == [
        "train", "train", "train", "validation", "test"]
    assert KNOWN_SOURCES["reactidle"].subject_of("002_genuine") == KNOWN_SOURCES["reactidle"].subject_of("002_acted")


def test_only_rigs_with_the_subjects_proportions_bound_the_body_augmentation():
    assert KNOWN_SOURCES["cmu_amc"].subject_bodies and KNOWN_SOURCES["hdm05"].subject_bodies
    assert not KNOWN_SOURCES["cmu_iclone"].subject_bodies and not KNOWN_SOURCES["reactidle"].subject_bodies


def test_validation_only_source_never_trains():
    sfu = KNOWN_SOURCES["sfu_accad"]
    assert sfu.use == "validation"
    for stem in ("0005_Walking001", "Male1_C11_RunTurnLeft90", "Nus_Subject0017_Run", "CircularRun"):
        assert sfu.split_of(sfu.subject_of(stem)) == "validation"


def test_user_folder_licence_and_hashed_splits(tmp_path):
    (tmp_path / "LICENSE.txt").write_text("CC BY-NC 4.0: non-commercial use only\n")
    info = source_info("studio", tmp_path)
    assert info.licence.startswith("LICENSE.txt: CC BY-NC") and info.use == "validation"
    plain = source_info("mine", tmp_path / "nothing")
    assert plain.use == "training" and plain.licence.startswith("unknown")
    assert plain.subject_of("kim_walk_02") == "mine/kim"
    splits = [plain.split_of(f"mine/s{i}") for i in range(200)]
    assert 0.7 < splits.count("train") / 200 < 0.9 and splits.count("test") > 5
    assert hashed_split("mine_s1") == hashed_split("mine_s1")


def test_categories_from_names():
    assert category_from_text("HDM_bd_depositFloorR_019_120") == "bend"
    assert category_from_text("HDM_mm_lieDownFloor_001_120") == "lie"
    assert category_from_text("alice_walk") == "walk"
    assert category_from_text("Male1_C11_RunTurnLeft90") == "run"
    assert category_from_text("07_01", "", "walk") == "walk"
    assert category_from_text("000_genuine") == "idle"
    assert category_from_text("take_017") == "other"

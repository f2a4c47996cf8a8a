"""What the library knows about each mocap source: licence, use, how file names name subjects and trials,
which subjects are held out, and motion categories from names.

Constants in one place: a source is a folder (``cmu/``, ``hdm05/``, ... in ``shared/data/mocap``, or a
user's own folder). A source this table does not know gets its licence from a ``LICENSE*`` / ``LICENCE*``
file in its folder (else "unknown: supplied by the user"), its subject from the file name's first token,
and a split from a hash of its subject, so a user's data is split by subject too.
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "CATEGORY_WORDS",
    "KNOWN_SOURCES",
    "SPLITS",
    "SourceInfo",
    "category_from_text",
    "hashed_split",
    "source_info",
]

#: The library's splits, in order.
SPLITS: tuple[str, ...] = ("train", "validation", "test")

_CMU_TERMS = (
    "CMU Graphics Lab Motion Capture Database terms: free for research and commercial use; do not resell the data. "
    "Acknowledge: \"The data used in this project was obtained from mocap.cs.cmu.edu. The database was created "
    "with funding from NSF EIA-0196217.\""
)


def _cmu_subject(stem: str) -> str | None:
    m = re.match(r"^(\d+)_\d+", stem)
    return f"cmu{int(m.group(1)):02d}" if m else None


def _cmu_trial(stem: str) -> str | None:
    m = re.match(r"^(\d+)_(\d+)", stem)
    return f"cmu{int(m.group(1)):02d}_{int(m.group(2)):02d}" if m else None


#: What each CMU subject of the shared folders mostly does (MORE_SOURCES.md, the CMU index): the category
#: of a trial whose own description is unknown.
_CMU_SUBJECT_CATEGORY = {"cmu01": "climb", "cmu03": "walk", "cmu05": "dance", "cmu06": "throw", "cmu07": "walk"}


def _cmu_category(stem: str) -> str | None:
    sub = _cmu_subject(stem)
    return _CMU_SUBJECT_CATEGORY.get(sub) if sub else None


def _hdm05_subject(stem: str) -> str | None:
    m = re.match(r"^HDM_([a-z]+)_", stem)
    return f"hdm05_{m.group(1)}" if m else None


def _reactidle_subject(stem: str) -> str | None:
    m = re.match(r"^(\d+)_", stem)
    return f"reactidle_{m.group(1)}" if m else None


def _sfu_accad_subject(stem: str) -> str | None:
    m = re.match(r"^(\d{4})_", stem) or re.match(r"^Nus_Subject(\d+)_", stem)
    if m:
        return f"sfu_{int(m.group(1)):04d}"
    m = re.match(r"^([A-Za-z]+\d*)_", stem)
    return f"accad_{m.group(1).lower()}" if m else f"sfu_{stem.lower()}"


def _first_token(stem: str) -> str:
    return re.split(r"[_\-\s.]+", stem)[0].lower() or stem.lower()


@dataclass(frozen=True)
class SourceInfo:
    """One mocap source.

    Attributes:
        name: the folder name.
        licence: the terms (with the acknowledgement a user of the data must give).
        use: 'training' (may go into shipped weights) or 'validation' (tests and validation only: never trained on).
        subject: file stem -> subject id, unique across sources (None: the file's first name token).
        trial: file stem -> trial id shared by copies of one recording in several sources (None: no duplicates).
        splits: subject id -> split for the held-out subjects; the others are 'train' ('validation' for a
            validation-only source).
        prefer: rank of this source's copy of a duplicated trial (lower wins: the original capture first).
        category: file stem -> the category to use when the names and descriptions name none (None: 'other').
        hashed: subjects not in ``splits`` get :func:`hashed_split` (a user's source) instead of 'train'.
        subject_bodies: the rig's proportions are the captured person's own (False for clips retargeted
            upstream onto one character, or a generic rig), so its fitted bodies bound the body augmentation.
    """

    name: str
    licence: str
    use: str = "training"
    subject: Callable[[str], str | None] | None = None
    trial: Callable[[str], str | None] | None = None
    splits: dict[str, str] = field(default_factory=dict)
    prefer: int = 5
    hashed: bool = False
    subject_bodies: bool = True
    category: Callable[[str], str | None] | None = None

    def subject_of(self, stem: str) -> str:
        """The subject id of a clip whose file stem is ``stem`` ('<source>/<first name token>' for a source
        without a rule: the slash keeps it apart from every known source's ids)."""
        sub = self.subject(stem) if callable(self.subject) else None
        return sub or f"{self.name}/{_first_token(stem)}"

    def trial_of(self, stem: str) -> str | None:
        """The trial id shared by copies of one recording (None: not known to be duplicated)."""
        return self.trial(stem) if callable(self.trial) else None

    def category_of(self, stem: str, *texts: str) -> str:
        """The motion category from the file stem and texts (folders, a description), else the source's
        default for the file, else 'other'."""
        found = category_from_text(stem, *texts)
        if found == "other" and callable(self.category):
            return self.category(stem) or "other"
        return found

    def split_of(self, subject: str) -> str:
        """Which split a subject belongs to under this source's rule."""
        if subject in self.splits:
            return self.splits[subject]
        if self.use == "validation":
            return "validation"
        return hashed_split(subject) if self.hashed else "train"


# CMU subjects held out: 03 (walks on uneven terrain) for test. Subject 07's twelve walks train: without
# them the train split holds half a minute of walking (the SFU walks and ACCAD runs validate walking).
_CMU_SPLITS = {"cmu03": "test"}
# HDM05: five actors; mm validates, tr tests, bd / bk / dg train.
_HDM05_SPLITS = {"hdm05_mm": "validation", "hdm05_tr": "test"}
# ReActIdle: file names number the performer (acted and genuine takes of one person share it).
_REACTIDLE_SPLITS = {"reactidle_002": "validation", "reactidle_011": "validation",
                     "reactidle_008": "test", "reactidle_014": "test"}

#: The sources of shared/data/mocap (see its MORE_SOURCES.md), by folder name.
KNOWN_SOURCES: dict[str, SourceInfo] = {
    s.name: s
    for s in (
        SourceInfo("cmu", _CMU_TERMS, subject=_cmu_subject, trial=_cmu_trial, splits=_CMU_SPLITS, prefer=1,
                   category=_cmu_category),
        SourceInfo("cmu_amc", _CMU_TERMS, subject=_cmu_subject, trial=_cmu_trial, splits=_CMU_SPLITS, prefer=0,
                   category=_cmu_category),
        SourceInfo("cmu_iclone", _CMU_TERMS, subject=_cmu_subject, trial=_cmu_trial, splits=_CMU_SPLITS, prefer=2,
                   category=_cmu_category, subject_bodies=False),  # one iClone character (1.78 m) for all,
        SourceInfo(
            "hdm05",
            "HDM05, Creative Commons Attribution-ShareAlike 3.0. Acknowledge: \"The data used in this project was "
            "obtained from HDM05.\" (Mueller et al., Documentation Mocap Database HDM05, Tech. Rep. CG-2007-2, "
            "Universitaet Bonn, 2007)",
            subject=_hdm05_subject, splits=_HDM05_SPLITS,
        ),
        SourceInfo(
            "reactidle",
            "ReActIdle, MIT licence; cite Atxa Landa et al., \"Evaluating Idle Animation Believability: a User "
            "Perspective\", arXiv 2509.05023",
            subject=_reactidle_subject, splits=_REACTIDLE_SPLITS,
            subject_bodies=False,  # a generic Rigify rig: hips 1.4-1.6x and feet 1.4-1.7x our proportions
        ),
        SourceInfo(
            "sfu_accad",
            "SFU Motion Capture Database and ACCAD (Ohio State) terms, not verified: tests and validation only",
            use="validation", subject=_sfu_accad_subject,
        ),
    )
}


def hashed_split(key: str, validation: float = 0.1, test: float = 0.1) -> str:
    """A fixed split for a subject no rule names: from the sha256 of its id (stable across machines)."""
    u = int(hashlib.sha256(key.encode()).hexdigest()[:8], 16) / 2**32
    return "test" if u < test else "validation" if u < test + validation else "train"


def source_info(name: str, folder: Path | None = None) -> SourceInfo:
    """The :class:`SourceInfo` of a source folder: the known table's, else one read from the folder."""
    if name in KNOWN_SOURCES:
        return KNOWN_SOURCES[name]
    licence = "unknown: supplied by the user (no LICENSE file in the folder)"
    use = "training"
    if folder is not None and folder.is_dir():
        for f in sorted(folder.iterdir()):
            if f.is_file() and re.match(r"(?i)^licen[cs]e", f.name):
                text = f.read_text(errors="replace").strip()
                licence = f"{f.name}: {text.splitlines()[0][:200]}" if text else f.name
                if re.search(r"(?i)(validation|tests?) only|non-?commercial", text[:2000]):
                    use = "validation"
                break
    return SourceInfo(name, licence, use=use, hashed=True)


#: Motion categories and the words (in file names, folder names and descriptions) that name them; the first
#: matching category wins, so specific ones come first.
CATEGORY_WORDS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("lie", ("lie", "lying", "liedown", "getup", "get up")),
    ("sit", ("sit", "chair", "sofa", "stool", "bench")),
    ("climb", ("climb", "ladder", "stairs", "hang")),
    ("squat", ("squat", "kneel", "crouch")),
    ("bend", ("bend", "deposit", "pick", "scoop", "lift", "wash")),
    ("reach", ("reach", "grab", "grasp")),
    ("kick", ("kick", "soccer")),
    ("throw", ("throw", "basketball", "dribble", "punch", "box", "sword")),
    ("jump", ("jump", "hop", "leap", "skip", "jack")),
    ("dance", ("dance", "pirouette", "cartwheel", "jete", "ballet")),
    ("run", ("run", "jog", "sprint")),
    ("walk", ("walk", "sneak", "stroll", "march", "uneven terrain", "step")),
    ("exercise", ("elbowtoknee", "elbow to knee", "rotatearms", "rotate arms", "stretch", "exercise")),
    ("idle", ("idle", "genuine", "acted", "stand", "balance", "wait", "look")),
)


def category_from_text(*texts: str) -> str:
    """The motion category the texts name (file stem, folder names, a description), else 'other'."""
    joined = " ".join(t for t in texts if t)
    low = re.sub(r"(?<=[a-z])(?=[A-Z])", " ", joined).lower()  # camelCase -> words
    low = re.sub(r"[^a-z]+", " ", low)
    squashed = low.replace(" ", "")
    for category, words in CATEGORY_WORDS:
        for word in words:
            if (" " in word and word in low) or (" " not in word and (re.search(rf"\b{word}", low)
                                                                    or word in squashed and len(word) > 5)):
                return category
    return "other"

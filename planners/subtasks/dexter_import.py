"""Importer for the paper authors' data (DEXTER-LLM-Plus `config.json`, `knowledge_base.json`).

It maps their names onto the domain's canonical ones and REPORTS every quirk instead of
hiding it: skill names that differ from table S2 (`inspect` vs `inspection`), skills
agents use but the skill list lacks, robot skill sets that differ from
table S2, feature names that differ from table S3 or from their own text, misspelt
resources (`mental_net`) and misspelt words in the plan texts (`rescure`), resources given
as a step's `target`. Each quirk says what was found and what the import did with it.

Outputs: the expert schemes in canonical names (ground truth for plan quality; written to
`configs/domain/<domain>/expert_schemes.json`), the corrected plan texts, the feature
instances as a scenario, and `domain_data()`: a one-file domain built from their data.

Misspellings are words close to a skill or resource word that are not English words; the
caller supplies the English word list (`english_words`; the embedding model's vocabulary,
`ltlswarm.drivers.llm.embedding.model_vocabulary()`, is what the CLI passes).
"""

from __future__ import annotations

import difflib
import itertools
import json
import re
from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ltlswarm.planners.subtasks.domain_model import Domain
from ltlswarm.planners.subtasks.retrieval import KeywordRetriever


@dataclass(frozen=True)
class Quirk:
    """One difference between the authors' data and the domain, and what the import did."""

    where: str
    found: str
    action: str

    def __str__(self) -> str:
        return f"{self.where}: {self.found} -> {self.action}"


@dataclass
class DexterImport:
    """Everything read from the authors' files, in canonical names."""

    quirks: list[Quirk] = field(default_factory=list)
    skill_map: dict[str, str] = field(default_factory=dict)  # theirs -> canonical
    feature_map: dict[str, str] = field(default_factory=dict)
    robot_types: dict[str, dict[str, Any]] = field(default_factory=dict)
    expert_schemes: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    plans: list[dict[str, Any]] = field(default_factory=list)
    instances: list[dict[str, Any]] = field(default_factory=list)
    source: str = ""

    def note(self, where: str, found: str, action: str) -> None:
        self.quirks.append(Quirk(where, found, action))

    def expert_schemes_json(self) -> dict[str, Any]:
        """The content of expert_schemes.json (schemes plus provenance and quirks)."""
        return {"source": self.source, "quirks": [str(q) for q in self.quirks],
                "schemes": self.expert_schemes}

    def domain_data(self, domain: Domain) -> dict[str, Any]:
        """A one-file domain (load with `build_domain`) built from the authors' data."""
        skills = {n: {"description": s.description, "aliases": list(s.aliases),
                      "phrases": list(s.phrases), "duration_s": s.duration_s,
                      "success": s.success} for n, s in domain.skills.items()}
        tasks = {}
        for task_type in self.expert_schemes:
            feature = domain.feature_types[task_type]
            tasks[task_type] = {"name": feature.description, "proposition": feature.proposition,
                                "category": feature.category, "aliases": list(feature.aliases),
                                "required_skills": dict(feature.required_skills)}
        resources = {n: {"description": r.description, "used_by": sorted(r.used_by),
                         "portable": r.portable, "aliases": list(r.aliases)}
                     for n, r in domain.resources.items()}
        return {"domain": {"name": f"{domain.name}_dexter",
                           "description": f"imported from {self.source}",
                           "exploration_skills": list(domain.exploration_skills)},
                "skills": skills, "robot_types": self.robot_types, "tasks": tasks,
                "resources": resources, "plans": self.plans,
                "groups": {name: {"description": g.description,
                                  "robots": [{"id": r.id, "type": r.type}
                                             for r in g.robots if r.type in self.robot_types]}
                           for name, g in domain.groups.items()},
                "expert_schemes": self.expert_schemes_json()}


def import_dexter(config_path: str | Path, domain: Domain,
                  knowledge_base_path: str | Path | None = None, *,
                  english_words: Collection[str] = frozenset()) -> DexterImport:
    """Read the authors' config (and plan library) against `domain`; quirks reported.

    `english_words`: words never taken for misspellings in the plan texts (without them
    an inflection such as "rescued" may be "corrected")."""
    config_path = Path(config_path)
    config = json.loads(config_path.read_text(encoding="utf-8"))
    result = DexterImport(source=config_path.name)
    _skills(config, domain, result)
    _agents(config, domain, result)
    _features(config, domain, result)
    _instances(config, result)
    if knowledge_base_path is not None:
        result.source += f" + {Path(knowledge_base_path).name}"
        texts = json.loads(Path(knowledge_base_path).read_text(encoding="utf-8"))
        _plans(texts, domain, result, english_words)
    return result


def _canonical_skill(name: str, domain: Domain, result: DexterImport, where: str) -> str | None:
    canonical = domain.canonical_skill(name)
    if canonical is None:
        result.note(where, f"skill {name!r} is not a skill of the domain", "left out")
    elif canonical != name and name not in result.skill_map:
        result.note(where, f"skill {name!r} is table S2's {canonical!r}", f"read as {canonical!r}")
    if canonical is not None:
        result.skill_map[name] = canonical
    return canonical


def _skills(config: dict, domain: Domain, result: DexterImport) -> None:
    for name in config.get("skills", {}):
        _canonical_skill(name, domain, result, "skills")
    missing = set(domain.skills) - set(result.skill_map.values())
    if missing:
        result.note("skills", f"no skill for table S2's {sorted(missing)}",
                    "kept the domain's skills")


def _agents(config: dict, domain: Domain, result: DexterImport) -> None:
    declared = set(config.get("skills", {}))
    for agent, spec in config.get("agent_types", {}).items():
        where = f"agent_types.{agent}"
        undeclared = [s for s in spec.get("skills", []) if s not in declared]
        if undeclared:
            result.note(where, f"uses skills missing from the skill list: {undeclared}",
                        "resolved through the domain's aliases")
        skills = sorted(filter(None, (_canonical_skill(s, domain, result, where)
                                      for s in spec.get("skills", []))))
        reference = domain.robot_types.get(agent)
        if reference is None:
            result.note(where, "robot type not in table S2", "imported as is")
        else:
            extra, lacking = set(skills) - reference.skills, reference.skills - set(skills)
            if extra or lacking:
                result.note(where, f"skills differ from table S2 (extra {sorted(extra)}, "
                                   f"lacking {sorted(lacking)})", "kept the authors' set")
            if float(spec.get("max_vel", reference.max_speed_mps)) != reference.max_speed_mps:
                result.note(where, f"max_vel {spec.get('max_vel')} differs from table S2",
                            "kept the authors' value")
        result.robot_types[agent] = {
            "name": str(reference.name if reference else agent),
            "platform": reference.platform if reference else "kinematic",
            "max_speed_mps": float(spec.get("max_vel", 1.0)), "skills": skills}


def _features(config: dict, domain: Domain, result: DexterImport) -> None:
    for name, spec in config.get("feature_types", {}).items():
        where = f"feature_types.{name}"
        canonical = domain.canonical_feature(name)
        if canonical is None:
            result.note(where, "feature type unknown to the domain", "left out")
            continue
        result.feature_map[name] = canonical
        if canonical != name:
            result.note(where, f"named {name!r}; table S3 says {canonical!r}",
                        f"read as {canonical!r}")
        for quoted in re.findall(r"'([a-z0-9_-]+)'", spec.get("context_analysis", "")):
            if quoted != name and domain.canonical_feature(quoted) in (None, canonical) \
                    and "_" in quoted:
                result.note(where, f"its context_analysis calls it {quoted!r}", "ignored")
        if spec.get("type") == "task":
            _required(spec, canonical, domain, result, where)
            schemes = [_scheme(sname, steps, domain, result, f"{where}.schemes.{sname}")
                       for sname, steps in spec.get("schemes", {}).items()]
            result.expert_schemes[canonical] = schemes


def _required(spec: dict, task: str, domain: Domain, result: DexterImport, where: str) -> None:
    theirs = [result.skill_map.get(s, s) for s in spec.get("basic_required_skills", [])]
    ours = [s for s, _ in domain.feature_types[task].required_skills]
    if theirs != ours:
        result.note(where, f"basic_required_skills {theirs} differ from table S3 {ours}",
                    "kept table S3")


def _scheme(name: str, steps: dict, domain: Domain, result: DexterImport,
            where: str) -> dict[str, Any]:
    out = []
    for step_id, step in steps.items():
        skill = _canonical_skill(step["required_skill"], domain, result, where)
        resource = _resource(step.get("resource", ""), domain, result, f"{where}.{step_id}")
        target = step.get("target", "this")
        if not resource and target not in ("", "this"):
            resource = _resource(target, domain, result, f"{where}.{step_id}")
            result.note(f"{where}.{step_id}", f"resource {target!r} given as the target",
                        "imported as the step's resource")
        out.append({"id": str(step_id), "skill": skill, "resource": resource or None,
                    "depends_on": [str(d) for d in step.get("dependency", [])]})
    return {"name": name, "steps": out}


def _resource(name: str, domain: Domain, result: DexterImport, where: str) -> str | None:
    if not name:
        return None
    canonical = domain.canonical_resource(name)
    if canonical is not None:
        return canonical
    close = difflib.get_close_matches(name, list(domain.resources), n=1, cutoff=0.8)
    if close:
        result.note(where, f"resource {name!r} is not a resource; closest is {close[0]!r}",
                    f"read as {close[0]!r}")
        return close[0]
    result.note(where, f"resource {name!r} unknown", "left out")
    return None


def _instances(config: dict, result: DexterImport) -> None:
    for name, spec in config.get("feature_instances", {}).items():
        kind = spec.get("type", "")
        canonical = result.feature_map.get(kind)
        if canonical is None:
            result.note(f"feature_instances.{name}", f"type {kind!r} unknown", "left out")
            continue
        if name.split(".")[0] not in (kind, canonical):
            result.note(f"feature_instances.{name}", f"instance name differs from its type "
                                                     f"{kind!r}", "kept the name as id")
        position = spec.get("position", [0.0, 0.0])
        result.instances.append({"id": name, "type": canonical, "position": position[:2],
                                 "discovered_time": float(spec.get("discovered_time", 0.0)),
                                 "visibility": spec.get("visibility", "")})


def _plans(texts: list[str], domain: Domain, result: DexterImport,
           english: Collection[str]) -> None:
    words, phrases = _vocabulary(domain)
    matcher = KeywordRetriever(domain.plans)
    for index, text in enumerate(texts):
        where = f"knowledge_base[{index}]"
        fixed = text
        tokens = re.findall(r"[A-Za-z]+", text)
        for first, second in itertools.pairwise(tokens):
            pair = f"{first} {second}".lower()
            correction = _close(pair, phrases)
            if correction:
                fixed = re.sub(rf"\b{first} {second}\b", correction, fixed, flags=re.I)
                result.note(where, f"{first + ' ' + second!r} looks like {correction!r}",
                            f"corrected to {correction!r}")
        for word in sorted(set(tokens)):
            if word.lower() in english:
                continue
            correction = _close(word.lower(), words)
            if correction:
                fixed = re.sub(rf"\b{word}\b", correction, fixed)
                result.note(where, f"word {word!r} looks like {correction!r}",
                            f"corrected to {correction!r}")
        task_type = matcher.search(fixed, 1)[0].task_type
        result.plans.append({"id": f"dexter_{task_type}", "task_type": task_type,
                             "source": "authors' knowledge_base.json", "text": fixed})


def _vocabulary(domain: Domain) -> tuple[set[str], set[str]]:
    """Single words (4+ letters) naming skills and resources; two-word resource names."""
    words: set[str] = set()
    phrases: set[str] = set()
    skill_names = [p for s in domain.skills.values() for p in (s.name, *s.aliases, *s.phrases)]
    resource_names = [p for r in domain.resources.values() for p in (r.name, *r.aliases)]
    for name in skill_names + resource_names:
        words.update(w for w in re.findall(r"[a-z]+", name.lower()) if len(w) >= 4)
    for name in resource_names:
        parts = re.findall(r"[a-z]+", name.lower())
        if len(parts) == 2:
            phrases.add(" ".join(parts))
    return words, phrases


def _close(text: str, vocabulary: set[str]) -> str | None:
    """The vocabulary entry `text` misspells, or None (exact words and inflections are not)."""
    if text in vocabulary or len(text) < 4:
        return None
    for candidate in difflib.get_close_matches(text, sorted(vocabulary), n=3, cutoff=0.85):
        if text.startswith(candidate) or candidate.startswith(text):
            return None  # an inflection (rescued, sprays) or a prefix
        if abs(len(text) - len(candidate)) <= 1:
            return candidate
    return None

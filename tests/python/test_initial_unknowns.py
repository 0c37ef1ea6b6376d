"""ModelStructure/InitialUnknowns of both FMUs, checked by perturbation: a state with
initial="approx" (one that initialization may replace) depends, after fmi2ExitInitializationMode,
on exactly the knowns its `dependencies` list (FMI 2.0: the knowns are the inputs and the
variables with initial="exact"). Every known is perturbed in turn, in a few configurations
that between them exercise every path of the initialization: an approx state that moves must
list the known (in every configuration), and every listed known must move it in at least one
configuration. Moving means any change of its bits."""

import shutil
import uuid

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

# Start-value changes that keep each model valid (relative, or absolute for a zero start).
REL = 1e-3
ABS = 1e-3


def _bumped(v):
    start = float(v.start) if v.type == "Real" else None
    if v.type == "Boolean":
        return None  # perturbed as a flag below
    if v.type == "Integer":
        return None
    x = start + (REL * abs(start) if start != 0.0 else ABS)
    if v.max is not None and x > float(v.max):
        x = start - (REL * abs(start) if start != 0.0 else ABS)
    return x


def _approx_after_init(unzipdir, md, sets, start_time=0.0):
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=f"deps-{uuid.uuid4().hex[:6]}")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=start_time)
        for v, x in sets:
            if v.type == "Boolean":
                fmu.setBoolean([v.valueReference], [x])
            else:
                fmu.setReal([v.valueReference], [x])
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        approx = [v for v in md.modelVariables if v.initial == "approx"]
        return dict(zip((v.name for v in approx), fmu.getReal([v.valueReference for v in approx])))
    finally:
        fmu.terminate()
        fmu.freeInstance()


# (start time, start values) per configuration.
CONFIGS = {
    "PassiveExo5": [(0.0, {"init_equilibrium": True})],
    "KneeExo4Bar": [
        # 2 mm above the equilibrium height, so that init_equilibrium moves y_hip
        (0.0, {"y_hip": +2e-3}),
        # the balance spring as given (k_spring 500 N/m on its anchors), not sized by seed eq. 8
        (0.0, {"y_hip": +2e-3, "spring_auto": False, "k_spring": +500.0}),
        # during the weight shift: the contralateral leg does not enter the statics
        (0.3, {"y_hip": +2e-3}),
    ],
}


@pytest.mark.parametrize("model", list(CONFIGS))
def test_initial_unknowns_list_exactly_the_knowns_they_depend_on(fmu_file, tmp_path, model):
    path = fmu_file(model)
    md = read_model_description(str(path))
    unzipdir = extract(str(path), unzipdir=str(tmp_path / model))
    by_name = {v.name: v for v in md.modelVariables}
    listed = {u.variable.name: {d.name for d in u.dependencies}
              for u in md.initialUnknowns if u.variable.initial == "approx"}
    assert listed, f"{model} has no state initialization replaces"
    knowns = [v for v in md.modelVariables
              if (v.causality == "input" or v.initial == "exact") and not v.name.startswith("solver")]
    moved_somewhere = {name: set() for name in listed}
    wrong = []
    for t0, config in CONFIGS[model]:
        base_sets = []
        for n, x in config.items():
            v = by_name[n]
            # a float is an offset from the start value, a bool the value itself
            base_sets.append((v, x if isinstance(x, bool) else float(v.start) + x))
        reference = _approx_after_init(unzipdir, md, base_sets, t0)
        assert set(reference) == set(listed)
        for v in knowns:
            if v.type == "Boolean":
                current = dict((s[0].name, s[1]) for s in base_sets).get(v.name, v.start in ("true", "1", True))
                x = not current
            else:
                x = _bumped(v)
                if x is None:
                    continue
                x += dict((s[0].name, s[1] - float(s[0].start)) for s in base_sets if s[0].type == "Real").get(v.name, 0.0)
            sets = [s for s in base_sets if s[0] is not v] + [(v, x)]
            after = _approx_after_init(unzipdir, md, sets, t0)
            for name, y0 in reference.items():
                if after[name] != y0:
                    moved_somewhere[name].add(v.name)
                    if v.name not in listed[name]:
                        wrong.append(f"t0 = {t0}, {config}: {name} moves with {v.name}, which it does not list")
    # Integer knowns (the four-bar's assembly branch) are not perturbed: another branch is
    # another mechanism, not a small change.
    unperturbed = {v.name for v in knowns if v.type == "Integer"}
    for name, deps in listed.items():
        for d in sorted(deps - moved_somewhere[name] - unperturbed):
            wrong.append(f"{name} lists {d}, which moves it in no configuration")
    assert not wrong, f"{model}:\n" + "\n".join(wrong)

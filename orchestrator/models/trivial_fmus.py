"""Small C FMUs of either FMI version, built on the native twins' skeleton: FMUs that are not
ours for the engine's tests (typed connections across versions, against fmpy) and a chain
without Python inside for the benchmark of the master's own cost.

Each model is a variable table and a few lines of C (the skeleton's ``model_*`` functions,
docs/fmus.md); :func:`build_trivial_fmu` compiles it with gcc into ``<name>.fmu``.
"""

from __future__ import annotations

import dataclasses
import tempfile
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from fuzzyslip_models.component import inp, out, param

from .native import build_native_fmu

# every trivial model's state (plain data, copied with the FMU state)
STATE_HEADER = "typedef struct ModelState {\n    double x;\n    int n;\n} ModelState;\n"


@dataclass(frozen=True)
class TrivialModel:
    """A variable table and the C bodies of ``model_start`` and ``model_step`` (``c`` is the
    instance; ``R(name)``, ``B(name)``, ``S(name)`` and ``c->v.integer[VR_name]`` its values,
    ``c->v.state`` a :data:`STATE_HEADER` struct, ``h`` the step)."""

    name: str
    description: str
    variables: tuple
    start_code: str
    step_code: str
    sources: tuple = field(default=(), compare=False)
    model_header: Path | None = field(default=None, compare=False)
    serializable: bool = True
    enumerations: dict = field(default_factory=dict)  # FMI 2.0: Integer variable -> {value: item name}
    # output -> inputs (the ModelStructure's dependencies); None: every output from every input
    feedthrough: dict | None = field(default_factory=dict)
    # C run whenever an input is set (and at the start): outputs with direct feedthrough
    # recomputed at once, as a tool's algebraic FMU does; "" for a sampled model
    outputs_code: str = ""
    # C run as Initialization Mode ends: what the FMU computes from the inputs it was given there
    exit_code: str = ""

    @property
    def origin(self) -> str:
        return f"fuzzyslip.models.trivial_fmus ({self.name})"

    def c_source(self) -> str:
        return (
            f"/* {self.name}: {self.description} */\n#include <math.h>\n#include <stdio.h>\n#include <string.h>\n"
            f'#include "component.h"\n'
            + (
                f"static void feedthrough_outputs(Instance *c, double time) {{ {self.outputs_code} }}\n"
                "void model_inputs_changed(Instance *c) { feedthrough_outputs(c, c->v.time); }\n"
                if self.outputs_code
                else ""
            )
            + "int model_configure(Instance *c) { (void)c; return 1; }\n"
            f"void model_start(Instance *c, double start_time) {{ (void)start_time; {self.start_code} }}\n"
            f"void model_after_exchange(Instance *c) {{ (void)c; {self.exit_code} }}\n"
            f"int model_step(Instance *c, double t, double h) {{ (void)t; (void)h; {self.step_code} return 1; }}\n"
        )


def pass_through(name: str) -> TrivialModel:
    """``y = u + 1`` at every step: the benchmark chain's link."""
    return TrivialModel(
        name,
        "pass-through y = u + 1, for measuring master overhead",
        (inp("u", "input", "1"), out("y", "output", "1")),
        "R(y) = 0.0;",
        "R(y) = R(u) + 1.0;",
    )


INTEGRATOR = TrivialModel(
    "Integrator",
    "x' = k u (explicit Euler per communication step), from x0",
    (
        param("k", "gain", "1", 1.0, tunable=True),
        param("x0", "initial value", "m", 0.0),
        inp("u", "rate", "m/s", 0.5),
        out("x", "integral", "m"),
    ),
    "R(x) = R(x0);",
    "R(x) += R(k) * R(u) * h;",
)

COUNTER = TrivialModel(
    "Counter",
    "counts its steps: n (integer), odd (boolean), label (string), y = n h (real)",
    (
        out("n", "steps done", "", 0),
        out("odd", "n is odd", "", False),
        out("label", "'odd' or 'even'", "", ""),
        out("y", "n times the step", "s"),
    ),
    'c->v.integer[VR_n] = 0; B(odd) = 0; snprintf(S(label), STRING_SIZE, "even"); R(y) = 0.0;',
    'int n = ++c->v.integer[VR_n]; B(odd) = n % 2; snprintf(S(label), STRING_SIZE, "%s", n % 2 ? "odd" : "even"); '
    "R(y) += h;",
)

TYPED_SINK = TrivialModel(
    "TypedSink",
    "y = m + (b ? 0.5 : 0) + 10 * len(s): reads an integer, a boolean and a string",
    (
        inp("m", "integer input", "", 0),
        inp("b", "boolean input", "", False),
        inp("s", "string input", "", ""),
        out("y", "what it read", "1"),
    ),
    "R(y) = 0.0;",
    "R(y) = c->v.integer[VR_m] + (B(b) ? 0.5 : 0.0) + 10.0 * (double)strlen(S(s));",
)


_EVERY_TYPE_OUTPUTS = (
    "int n = c->v.state.n; R(real_out) = R(real_in) + 0.5 * n; "
    "c->v.integer[VR_integer_out] = c->v.integer[VR_integer_in] - n; B(boolean_out) = B(boolean_in) != (n % 2 == 1); "
    'snprintf(S(string_out), STRING_SIZE, "%s #%d", S(string_in), n); '
    "c->v.integer[VR_level_out] = 1 + (c->v.integer[VR_level_in] - 1 + n) % 3;"
)

EVERY_FMI2_TYPE = TrivialModel(
    "EveryType2",
    "an input and an output of every FMI 2.0 type: each output is its input changed by the number of steps n",
    (
        inp("real_in", "a Real input", "m", 2.25),
        out("real_out", "real_in + 0.5 n", "m"),
        inp("integer_in", "an Integer input", "", -2_000_000_000),
        out("integer_out", "integer_in - n", "", 0),
        inp("boolean_in", "a Boolean input", "", True),
        out("boolean_out", "boolean_in, flipped at odd n", "", False),
        inp("string_in", "a String input", "", "in"),
        out("string_out", "string_in and n", "", ""),
        inp("level_in", "an Enumeration input", "", 2),
        out("level_out", "the level n steps after level_in (1, 2, 3, 1, ...)", "", 0),
    ),
    "c->v.state.n = 0; " + _EVERY_TYPE_OUTPUTS,
    "c->v.state.n++; " + _EVERY_TYPE_OUTPUTS,
    enumerations=dict.fromkeys(("level_in", "level_out"), {1: "low", 2: "middle", 3: "high"}),
)


def build_trivial_fmu(model: TrivialModel, out_dir: Path, fmi_version: int = 2) -> Path:
    """Compile ``model`` as an FMI ``fmi_version`` co-simulation FMU ``out_dir/<name>.fmu``."""
    if model.enumerations and fmi_version != 2:
        raise ValueError(
            f"{model.name}: Enumerations of trivial models are FMI 2.0 (FMI 3.0: fuzzyslip.models.typed_fmus)"
        )
    out_dir = Path(out_dir)
    with tempfile.TemporaryDirectory(prefix="fuzzyslip_trivial_") as tmp:
        tmp = Path(tmp)
        source, header = tmp / f"{model.name}.c", tmp / f"{model.name}_state.h"
        source.write_text(model.c_source())
        header.write_text(STATE_HEADER + ("#define MODEL_INPUTS_CHANGED 1\n" if model.outputs_code else ""))
        guid = str(uuid.uuid5(uuid.NAMESPACE_URL, f"fuzzyslip-trivial:{model.name}:{fmi_version}"))
        return build_native_fmu(
            dataclasses.replace(model, sources=(source,), model_header=header), out_dir, guid, fmi_version=fmi_version
        )


def trivial_chain(folder: Path, length: int = 4, steps: int = 23000, fmi_version: int = 2) -> Path:
    """Build ``length`` pass-through C FMUs and a scenario chaining them; returns the scenario."""
    folder = Path(folder)
    for i in range(length):
        build_trivial_fmu(pass_through(f"Trivial{i}"), folder, fmi_version)
    lines = [
        'name = "trivial_chain"',
        "connections = [" + ", ".join(f'"t{i}.y -> t{i + 1}.u"' for i in range(length - 1)) + "]",
        "[run]",
        f"stop_time = {steps * 0.001}",
        "step = 0.001",
    ]
    for i in range(length):
        lines += [f"[instances.t{i}]", f'fmu = "Trivial{i}.fmu"']
    path = folder / "trivial_chain.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def algebraic(name: str, law: str = "R(k) * R(u)", description: str = "y = k u + b sin(w t)") -> TrivialModel:
    """An algebraic block with direct feedthrough, as tools export them: ``y = law + b sin(w t)``
    recomputed whenever ``u`` is set (and after every step, at its end time), ``y`` declared
    dependent on ``u``. ``law`` is C in ``R(u)`` and ``R(k)`` (``math.h`` is included)."""
    return TrivialModel(
        name,
        f"{description}, at once (direct feedthrough: an algebraic loop's block)",
        (
            param("k", "gain", "1", 1.0, tunable=True),
            param("b", "amplitude of the time signal", "1", 0.0, tunable=True),
            param("w", "angular frequency of the time signal", "rad/s", 0.0, tunable=True),
            inp("u", "input", "1"),
            out("y", "output", "1"),
        ),
        "feedthrough_outputs(c, start_time);",
        "feedthrough_outputs(c, t + h);",
        feedthrough={"y": ("u",)},
        outputs_code=f"R(y) = {law} + R(b) * sin(R(w) * time);",
    )


def trivial_loop(folder: Path, steps: int = 23000, loops: str = "solve", fmi_version: int = 2) -> Path:
    """Build two algebraic C FMUs in a loop (a = 0.5 b + sin 2t, b = a: a = 2 sin 2t) and its
    scenario with ``[run] loops = loops``; returns the scenario (the benchmark's loop)."""
    folder = Path(folder)
    for name in ("LoopA", "LoopB"):
        build_trivial_fmu(algebraic(name), folder, fmi_version)
    lines = [
        f'name = "trivial_loop_{loops}"',
        'connections = ["a.y -> b.u", "b.y -> a.u"]',
        "[run]",
        f"stop_time = {steps * 0.001}",
        "step = 0.001",
        f'loops = "{loops}"',
        "[instances.a]",
        'fmu = "LoopA.fmu"',
        "start = { k = 0.5, b = 1.0, w = 2.0 }",
        "[instances.b]",
        'fmu = "LoopB.fmu"',
    ]
    path = folder / f"trivial_loop_{loops}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path

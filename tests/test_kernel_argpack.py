"""The stepping kernel's argument packs (kernels/_integrator.py) and the Taichi 1.7 behaviour they rely on.

The integrator kernel takes its ndarrays in three ``ti.types.argpack``'s; ``advance`` keeps the flat
call signature the host uses. The first test checks that the packed kernel reproduces the trajectory of
the former flat-argument kernel (stored in kernel_argpack_reference.npz, made with it: 2 configurations,
200 RK4 steps in chunks of 64, every 10th sample kept). The others pin what the comment at ``ModelPack``
says about argpacks, on small kernels, so a Taichi upgrade that changes it shows here.
"""

from pathlib import Path

import numpy as np
import pytest

from mwa_kernels._runtime import ensure_runtime

REFERENCE = Path(__file__).with_name("kernel_argpack_reference.npz")


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return ""


def _ti():
    """``ti``, imported the package's way (after the runtime, which keeps Taichi's import quiet)."""
    ensure_runtime()
    from mwa_kernels.kernels._taichi import ti

    return ti


def test_packed_integrator_reproduces_the_flat_argument_kernel():
    from mwa_kernels.dynamics import simulate

    ti = _ti()

    ref = np.load(REFERENCE)
    dt = 1e-5
    from mwa_kernels import Parameters

    ds = simulate(
        Parameters.paper(),  # the wheel the reference was made with
        speed_rpm=[1500.0, 4200.0],
        t_end=200 * dt,
        dt=dt,
        sample_rate=1 / dt,
        record_dofs=True,
        chunk_samples=64,  # several calls: the state and warm starts carried between them too
    )
    assert (ds.status.values == 0).all()
    np.testing.assert_array_equal(ds.ball_failures.values, ref["ball_failures"])
    np.testing.assert_array_equal(ds.balls_lost_contact.values, ref["balls_lost_contact"])
    # Taichi compiles for the host CPU with fast math, so another CPU model or Taichi version may round
    # differently, and so may another numpy (the start, the static equilibrium, is solved by its LAPACK):
    # bit for bit where the reference was made, to round-off elsewhere (a reference without the numpy
    # it was made with, as this one, counts as made elsewhere)
    same_build = (
        str(ref["cpu"]) == _cpu_model()
        and str(ref["taichi"]) == ".".join(map(str, ti.__version__))
        and "numpy" in ref.files
        and str(ref["numpy"]) == np.__version__
    )
    for name in ("channels", "dofs", "velocities", "accelerations"):
        got = ds[name].values[:, 9::10]
        if same_build and ensure_runtime().precision == "f64":
            np.testing.assert_array_equal(got, ref[name], err_msg=name)
        else:
            scale = np.abs(ref[name]).max(axis=(0, 1))
            np.testing.assert_allclose(got, ref[name], rtol=1e-6, atol=1e-9 * scale.max(), err_msg=name)


def test_integrator_packs_hold_every_array_of_the_flat_signature():
    ti = _ti()
    from mwa_kernels.kernels import _integrator as K

    members = [*K.ModelPack.members, *K.CarryPack.members, *K.RecordPack.members]
    assert len(members) == len(set(members)) == 20  # the 19 arrays and record_dofs, once each
    assert K.RecordPack.members["record_dofs"] == ti.i32


# --- Taichi 1.7 argpack behaviour on small kernels -------------------------------------------------


def _pack_kernels():
    ti = _ti()
    fp = ti.f64 if ensure_runtime().precision == "f64" else ti.f32
    pack = ti.types.argpack(
        table=ti.types.ndarray(ndim=2),
        blocks=ti.types.ndarray(ndim=3),
        flags=ti.types.ndarray(ndim=1),
        counts=ti.types.ndarray(ndim=1),
        weight=fp,
        add=ti.i32,
    )

    @ti.func
    def trace(p: ti.template(), c):
        s = 0.0
        for k in range(p.blocks.shape[1]):
            s += p.blocks[c, k, k] * p.weight
        return s

    @ti.func
    def trace_of(blocks: ti.template(), c, weight):
        s = 0.0
        for k in range(blocks.shape[1]):
            s += blocks[c, k, k] * weight
        return s

    @ti.kernel
    def packed(p: pack, out: ti.types.ndarray(ndim=1)):
        for c in range(p.table.shape[0]):
            if p.flags[c] == 0:
                # the whole pack into one ti.func, a member into another
                out[c] = trace(p, c) + trace_of(p.blocks, c, p.weight) + p.table[c, 0]
                p.table[c, 1] = out[c]
                p.counts[c] += p.add

    @ti.kernel
    def flat(
        table: ti.types.ndarray(ndim=2),
        blocks: ti.types.ndarray(ndim=3),
        flags: ti.types.ndarray(ndim=1),
        counts: ti.types.ndarray(ndim=1),
        weight: float,
        add: ti.i32,
        out: ti.types.ndarray(ndim=1),
    ):
        for c in range(table.shape[0]):
            if flags[c] == 0:
                out[c] = trace_of(blocks, c, weight) + trace_of(blocks, c, weight) + table[c, 0]
                table[c, 1] = out[c]
                counts[c] += add

    return pack, packed, flat


def test_argpack_with_ndarray_members_matches_flat_arguments():
    dtype = ensure_runtime().dtype
    pack, packed, flat = _pack_kernels()
    rng = np.random.default_rng(1)
    table, blocks = rng.random((6, 3)).astype(dtype), rng.random((6, 4, 4)).astype(dtype)
    flags = np.zeros(6, np.int32)
    flags[2] = 1
    counts = np.zeros(6, np.int64)
    out = np.zeros(6, dtype)
    table2, counts2, out2 = table.copy(), counts.copy(), out.copy()
    packed(pack(table=table, blocks=blocks, flags=flags, counts=counts, weight=0.5, add=3), out)
    flat(table2, blocks, flags, counts2, 0.5, 3, out2)
    np.testing.assert_array_equal(out, out2)
    np.testing.assert_array_equal(table, table2)  # written through the pack into the numpy array
    np.testing.assert_array_equal(counts, [3, 3, 0, 3, 3, 3])


def test_argpack_float_member_must_be_a_taichi_float_type():
    ti = _ti()
    untyped = ti.types.argpack(x=float)
    with pytest.raises(ValueError, match="Argument type mismatch"):
        untyped(x=1.5)


def test_argpack_member_name_cannot_be_a_kernel_local():
    ti = _ti()
    pack = ti.types.argpack(tl=ti.types.ndarray(ndim=1))

    @ti.kernel
    def clash(p: pack):
        for c in range(p.tl.shape[0]):
            tl = p.tl[c] + 1.0
            p.tl[c] = tl

    with pytest.raises(Exception, match="immutable"):
        clash(pack(tl=np.zeros(3, ensure_runtime().dtype)))

#!/usr/bin/python3
"""Rewrites an HDF5 file of the pipeline with h5py, as another program would have written it.

    h5py_rewrite.py IN OUT [IN OUT ...] [--strings FORM] [--attrs scalar|array1] [--floats DTYPE] [--ints DTYPE]

--strings: how every string attribute and string dataset is stored
    vlen-utf8 (h5py's default for str), vlen-ascii, fixed-ascii (numpy bytes), fixed-utf8,
    fixed-spacepad (Fortran style: blank padded, via the low-level API)
--attrs:   scalar attributes stay scalars, or become one-element arrays (array1)
--floats:  numpy dtype of every float dataset and attribute, e.g. <f8 >f8 <f4 >f4 <f2
--ints:    numpy dtype of every integer dataset and attribute, e.g. <i8 >i4 <u4 (unsigned
           data stays unsigned)
Used by the tests of "files written by others" (docs/DESIGN.md §2).
"""
import argparse

import h5py
import numpy as np


def string_dtype(form, nbytes):
    if form == "vlen-utf8":
        return h5py.string_dtype("utf-8")
    if form == "vlen-ascii":
        return h5py.string_dtype("ascii")
    if form == "fixed-ascii":
        return h5py.string_dtype("ascii", max(nbytes, 1))
    if form == "fixed-utf8":
        return h5py.string_dtype("utf-8", max(nbytes, 1))
    raise SystemExit("unknown string form " + form)


def spacepad_type(nbytes):
    t = h5py.h5t.C_S1.copy()
    t.set_size(max(nbytes, 1))
    t.set_strpad(h5py.h5t.STR_SPACEPAD)
    return t


def as_text(v):
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if isinstance(v, np.ndarray):
        return [as_text(x) for x in v.tolist()]
    return v if isinstance(v, str) else str(v)


def write_string_attr(obj, name, text, a):
    data = text.encode("utf-8")
    shape = (1,) if a.attrs == "array1" else ()
    if a.strings == "fixed-spacepad":
        t = spacepad_type(len(data))
        space = h5py.h5s.create_simple(shape) if shape else h5py.h5s.create(h5py.h5s.SCALAR)
        if name in obj.attrs:
            del obj.attrs[name]
        attr = h5py.h5a.create(obj.id, name.encode(), t, space)
        buf = np.array(data.ljust(max(len(data), 1)), dtype="S%d" % max(len(data), 1))
        attr.write(buf.reshape(shape) if shape else buf)
        return
    dt = string_dtype(a.strings, len(data))
    val = data if a.strings.startswith("fixed") else text
    obj.attrs.create(name, np.array([val] if shape else val, dtype=dt), dtype=dt)


def convert_number(v, a):
    arr = np.asarray(v)
    if arr.dtype.kind == "f" and a.floats:
        arr = arr.astype(np.dtype(a.floats))
    elif arr.dtype.kind in "iu" and a.ints:
        want = np.dtype(a.ints)
        if arr.dtype.kind == "u" and want.kind == "i":
            want = np.dtype(want.byteorder + "u" + str(want.itemsize))
        arr = arr.astype(want)
    return arr


def copy_attrs(src, dst, a):
    for name, v in src.attrs.items():
        if isinstance(v, (bytes, str)) or (isinstance(v, np.ndarray) and v.dtype.kind in "OSU"):
            t = as_text(v)
            if isinstance(t, list):
                dst.attrs[name] = t  # string arrays: h5py's own form
            else:
                write_string_attr(dst, name, t, a)
        else:
            arr = convert_number(v, a)
            if arr.ndim == 0 and a.attrs == "array1":
                arr = arr.reshape(1)
            dst.attrs.create(name, arr, dtype=arr.dtype)


def copy_dataset(name, d, out, a):
    if h5py.check_string_dtype(d.dtype) is not None:
        texts = [as_text(x) for x in d[()].reshape(-1).tolist()]
        n = max([len(t.encode()) for t in texts] + [1])
        if a.strings == "fixed-spacepad":
            t = spacepad_type(n)
            space = h5py.h5s.create_simple(d.shape)
            dsid = h5py.h5d.create(out.id, name.encode(), t, space)
            buf = np.array([t_.encode().ljust(n) for t_ in texts], dtype="S%d" % n).reshape(d.shape)
            dsid.write(h5py.h5s.ALL, h5py.h5s.ALL, buf)
            nd = out[name]
        else:
            dt = string_dtype(a.strings, n)
            vals = [t.encode() for t in texts] if a.strings.startswith("fixed") else texts
            nd = out.create_dataset(name, data=np.array(vals, dtype=dt).reshape(d.shape), dtype=dt)
    else:
        arr = convert_number(d[()], a)
        maxshape = d.maxshape if d.chunks else None
        nd = out.create_dataset(name, data=arr, dtype=arr.dtype, maxshape=maxshape,
                                chunks=d.chunks if d.chunks else None)
    copy_attrs(d, nd, a)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("paths", nargs="+", help="IN OUT pairs")
    p.add_argument("--strings", default="vlen-utf8")
    p.add_argument("--attrs", default="scalar")
    p.add_argument("--floats", default="")
    p.add_argument("--ints", default="")
    a = p.parse_args()
    if len(a.paths) % 2:
        raise SystemExit("expected IN OUT pairs")
    for src_path, dst_path in zip(a.paths[0::2], a.paths[1::2]):
        rewrite(src_path, dst_path, a)


def rewrite(src_path, dst_path, a):
    with h5py.File(src_path, "r") as src, h5py.File(dst_path, "w") as out:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                copy_dataset(name, obj, out, a)
            else:
                g = out.require_group(name)
                copy_attrs(obj, g, a)
        src.visititems(visit)
        copy_attrs(src, out, a)


if __name__ == "__main__":
    main()

// copied verbatim by ahcgen from ahcgen/package_runtime/pyext/ahc_pyext.h into every generated package; do not edit
/* The helpers of a package's CPython extension module (pyext/<name>_pyext.c, which includes
 * it; it includes Python.h and numpy's arrayobject.h itself): reading an array input in place, the
 * finiteness check, the bytes of a C struct, a new float64 array.  Static functions: one
 * translation unit includes them, and they define no symbol. */
#ifndef AHC_PYEXT_H
#define AHC_PYEXT_H

#ifndef PY_SSIZE_T_CLEAN
#define PY_SSIZE_T_CLEAN
#endif
#include <Python.h>
#ifndef NPY_NO_DEPRECATED_API
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#endif
#include <numpy/arrayobject.h>
#include <float.h>
#include <math.h>
#include <string.h>

/* One array input: its data, and the buffer view to release if one was taken. */
typedef struct {
    const double *data;
    Py_buffer view;
    int held;
} arg_t;

/* 1: A->data holds OBJ's doubles, OBJ being a C-contiguous (aligned, native byte order)
 * float64 array or buffer of shape (d0) (ndim 1) or (d0, d1) (ndim 2); 0: not so (no
 * exception set, nothing to release).  A numpy array is read directly (its buffer export
 * costs more than the tick of a small robot); any other object through the buffer protocol,
 * format "d", itemsize 8. */
static int exact_doubles(PyObject *obj, arg_t *a, int ndim, Py_ssize_t d0, Py_ssize_t d1)
{
    a->held = 0;
    if (PyArray_CheckExact(obj)) {
        PyArrayObject *arr = (PyArrayObject *)obj;
        const npy_intp *dims = PyArray_DIMS(arr);
        if (PyArray_TYPE(arr) != NPY_DOUBLE || !PyArray_ISNOTSWAPPED(arr) || !PyArray_ISALIGNED(arr)
            || !PyArray_IS_C_CONTIGUOUS(arr) || PyArray_NDIM(arr) != ndim
            || dims[0] != d0 || (ndim == 2 && dims[1] != d1))
            return 0;
        a->data = (const double *)PyArray_DATA(arr);
        return 1;
    }
    if (!PyObject_CheckBuffer(obj)) return 0;
    if (PyObject_GetBuffer(obj, &a->view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) {
        PyErr_Clear();
        return 0;
    }
    if (a->view.itemsize != (Py_ssize_t)sizeof(double) || a->view.format == NULL
        || strcmp(a->view.format, "d") != 0 || a->view.ndim != ndim || a->view.shape == NULL
        || a->view.shape[0] != d0 || (ndim == 2 && a->view.shape[1] != d1)
        || a->view.len != d0 * (ndim == 2 ? d1 : 1) * (Py_ssize_t)sizeof(double)
        || ((size_t)a->view.buf % sizeof(double)) != 0) {
        PyBuffer_Release(&a->view);
        return 0;
    }
    a->data = (const double *)a->view.buf;
    a->held = 1;
    return 1;
}

/* 1 when the COUNT doubles at X are all finite (branch-free, as <prefix>_finite). */
static int all_finite(const double *x, Py_ssize_t count)
{
    Py_ssize_t i;
    int bad = 0;
    for (i = 0; i < count; ++i) bad |= !(fabs(x[i]) <= DBL_MAX);
    return !bad;
}

static void release(arg_t *args, int count)
{
    int i;
    for (i = 0; i < count; ++i)
        if (args[i].held) PyBuffer_Release(&args[i].view);
}

/* The bytes of a C struct of SIZE bytes (the gains, the table), or NULL with TypeError. */
static const void *struct_bytes(PyObject *obj, size_t size, const char *what)
{
    if (!PyBytes_CheckExact(obj) || (size_t)PyBytes_GET_SIZE(obj) != size) {
        PyErr_Format(PyExc_TypeError, "%s must be the %zu bytes of its C struct", what, size);
        return NULL;
    }
    return PyBytes_AS_STRING(obj);
}

static PyObject *new_doubles(int ndim, npy_intp d0, npy_intp d1)
{
    npy_intp dims[2];
    dims[0] = d0;
    dims[1] = d1;
    return PyArray_SimpleNew(ndim, dims, NPY_DOUBLE);
}

#endif /* AHC_PYEXT_H */

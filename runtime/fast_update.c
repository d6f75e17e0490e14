/* sepahrs.runtime._fast_update: Estimator.update's per-sample call into the C runtime without ctypes.
 *
 * An Updater holds the address of sepahrs_update (of the library runtime/c_backend.py loaded), the state it
 * updates (a ctypes sepahrs_state, kept alive by the Updater) and the Status of each status value (a dict).
 * Called with (gyr, acc, mag, dt) it reads the three vectors straight from a float64 array of shape (3,) or a
 * list or tuple of three floats (mag may be None), dt from a float or an int, calls sepahrs_update and returns
 * the sample's Status. Anything else it does not convert: it returns NotImplemented without touching the state,
 * and the caller takes the general path (NumPy's conversion and its errors). It needs no model: only
 * sepahrs_update's signature in double precision, so a regenerated model does not rebuild it. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

typedef uint32_t (*update_function)(void *state, const double *gyr, const double *acc, const double *mag,
                                    double dt);

typedef struct {
    PyObject_HEAD
    vectorcallfunc vectorcall; /* updater_call: the call without an argument tuple */
    update_function update;
    Py_buffer state; /* the ctypes state's memory, held for the Updater's life */
    PyObject *flags; /* {status value: Status}, a dict whose __missing__ makes the Status of a new value */
} Updater;

/* 1 and the three components in out if vector is a float64 (3,) buffer or a list or tuple of three floats; else
 * 0 (and no Python error). */
static int read_vector(PyObject *vector, double out[3])
{
    if (PyList_CheckExact(vector) || PyTuple_CheckExact(vector)) {
        PyObject **items;
        int i;
        if (PySequence_Fast_GET_SIZE(vector) != 3) {
            return 0;
        }
        items = PySequence_Fast_ITEMS(vector);
        for (i = 0; i < 3; ++i) {
            if (!PyFloat_CheckExact(items[i])) {
                return 0;
            }
            out[i] = PyFloat_AS_DOUBLE(items[i]);
        }
        return 1;
    }
    if (PyObject_CheckBuffer(vector)) {
        Py_buffer view;
        int taken;
        if (PyObject_GetBuffer(vector, &view, PyBUF_FORMAT | PyBUF_ND) != 0) {
            PyErr_Clear();
            return 0;
        }
        taken = view.ndim == 1 && view.shape[0] == 3 && view.itemsize == (Py_ssize_t)sizeof(double) &&
                view.format != NULL && strcmp(view.format, "d") == 0;
        if (taken) {
            memcpy(out, view.buf, 3 * sizeof(double));
        }
        PyBuffer_Release(&view);
        return taken;
    }
    return 0;
}

static PyObject *updater_call(PyObject *self, PyObject *const *args, size_t nargsf, PyObject *kwnames)
{
    Updater *updater = (Updater *)self;
    double gyr[3], acc[3], mag[3], dt;
    PyObject *key, *status;
    uint32_t value;
    if (PyVectorcall_NARGS(nargsf) != 4 || kwnames != NULL) {
        PyErr_SetString(PyExc_TypeError, "Updater takes (gyr, acc, mag, dt)");
        return NULL;
    }
    if (!read_vector(args[0], gyr) || !read_vector(args[1], acc) ||
        (args[2] != Py_None && !read_vector(args[2], mag)) ||
        !(PyFloat_CheckExact(args[3]) || PyLong_CheckExact(args[3]))) {
        Py_RETURN_NOTIMPLEMENTED;
    }
    dt = PyFloat_AsDouble(args[3]);
    if (dt == -1.0 && PyErr_Occurred()) {
        return NULL; /* an int too large for a double */
    }
    value = updater->update(updater->state.buf, gyr, acc, args[2] == Py_None ? NULL : mag, dt);
    key = PyLong_FromUnsignedLong(value);
    if (key == NULL) {
        return NULL;
    }
    status = PyDict_GetItemWithError(updater->flags, key);
    if (status != NULL) {
        Py_INCREF(status);
    } else if (!PyErr_Occurred()) {
        status = PyObject_GetItem(updater->flags, key); /* the dict's __missing__ */
    }
    Py_DECREF(key);
    return status;
}

static int updater_init(PyObject *self, PyObject *args, PyObject *kwargs)
{
    Updater *updater = (Updater *)self;
    unsigned long long function;
    PyObject *state, *flags;
    static char *names[] = {"function", "state", "flags", NULL};
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "KOO!", names, &function, &state, &PyDict_Type, &flags)) {
        return -1;
    }
    if (function == 0) {
        PyErr_SetString(PyExc_ValueError, "the address of sepahrs_update is NULL");
        return -1;
    }
    if (updater->state.obj != NULL) {
        PyErr_SetString(PyExc_TypeError, "an Updater is initialised once");
        return -1;
    }
    if (PyObject_GetBuffer(state, &updater->state, PyBUF_WRITABLE) != 0) {
        return -1;
    }
    updater->update = (update_function)(uintptr_t)function;
    Py_INCREF(flags);
    updater->flags = flags;
    return 0;
}

static void updater_dealloc(PyObject *self)
{
    Updater *updater = (Updater *)self;
    if (updater->state.obj != NULL) {
        PyBuffer_Release(&updater->state);
    }
    Py_XDECREF(updater->flags);
    Py_TYPE(self)->tp_free(self);
}

static PyObject *updater_new(PyTypeObject *type, PyObject *args, PyObject *kwargs)
{
    Updater *updater = (Updater *)type->tp_alloc(type, 0); /* zeroed: no state, no flags yet */
    (void)args;
    (void)kwargs;
    if (updater != NULL) {
        updater->vectorcall = updater_call;
    }
    return (PyObject *)updater;
}

static PyObject *updater_tp_call(PyObject *self, PyObject *args, PyObject *kwargs)
{
    return PyVectorcall_Call(self, args, kwargs);
}

static PyTypeObject UpdaterType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "sepahrs.runtime._fast_update.Updater",
    .tp_doc = PyDoc_STR("Updater(function, state, flags): sepahrs_update on state, called with (gyr, acc, mag, dt); "
                        "NotImplemented for inputs it does not convert"),
    .tp_basicsize = sizeof(Updater),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_VECTORCALL,
    .tp_vectorcall_offset = offsetof(Updater, vectorcall),
    .tp_new = updater_new,
    .tp_init = updater_init,
    .tp_dealloc = updater_dealloc,
    .tp_call = updater_tp_call,
};

static struct PyModuleDef fast_update_module = {
    PyModuleDef_HEAD_INIT, "_fast_update", "Estimator.update's call into the C runtime without ctypes.", -1, NULL,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__fast_update(void)
{
    PyObject *module;
    if (PyType_Ready(&UpdaterType) < 0) {
        return NULL;
    }
    module = PyModule_Create(&fast_update_module);
    if (module == NULL) {
        return NULL;
    }
    Py_INCREF(&UpdaterType);
    if (PyModule_AddObject(module, "Updater", (PyObject *)&UpdaterType) < 0) {
        Py_DECREF(&UpdaterType);
        Py_DECREF(module);
        return NULL;
    }
    return module;
}

/*
 * kanegen: the Python extension module of one compiled part of a model, included from
 * templates/ at the end of <model>.c and <model>_cs.c after KG_TABLE, KG_MODULE (the module's
 * name) and KG_CAPSULE (the table's type). The module holds only the table in a capsule, the
 * model's name, the sources hash and the ABI: everything else lives in the generic wrapper
 * kanegen.kernel_wrapper, compiled once with kanegen.
 */
#define KG_STR_(x) #x
#define KG_STR(x) KG_STR_(x)
#define KG_CAT_(a, b) a##b
#define KG_CAT(a, b) KG_CAT_(a, b)

static struct PyModuleDef kg_module_def = {
    PyModuleDef_HEAD_INIT, KG_STR(KG_MODULE),
    "Compiled kernels of the kanegen model " KG_MODEL_NAME
    " (use through kanegen.load or kanegen.kernel_wrapper).", -1, NULL,
};

PyMODINIT_FUNC KG_CAT(PyInit_, KG_MODULE)(void)
{
    PyObject *m = PyModule_Create(&kg_module_def);
    if (m == NULL) return NULL;
    PyObject *table = PyCapsule_New((void *)&KG_TABLE, KG_CAPSULE, NULL);
    if (table == NULL || PyModule_AddObject(m, "TABLE", table) < 0) {
        Py_XDECREF(table);
        Py_DECREF(m);
        return NULL;
    }
    if (PyModule_AddStringConstant(m, "MODEL", KG_MODEL_NAME) < 0
        || PyModule_AddStringConstant(m, "SOURCES_SHA256", KG_SOURCES_SHA256) < 0
        || PyModule_AddIntConstant(m, "ABI", KG_ABI) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}

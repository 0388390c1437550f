/*
 * The tables the library exports so that Python checks its mirrors when it loads the
 * library (marine_pbc/sim/native/_native.py): the field tables of the three context
 * structures, the members of the enums and the shared constants, all generated from the
 * X-macro lists of _mpbc.h; and the structures' sizes.
 */
#include "_internal.h"

long mpbc_ctx_size(void) { return (long)sizeof(mpbc_ctx); }
long mpbc_act_size(void) { return (long)sizeof(mpbc_act); }
long mpbc_faults_size(void) { return (long)sizeof(mpbc_faults); }

#define MPBC_FIELD_S(type, name) \
  {#name, #type, (long)offsetof(MPBC_STRUCT, name), (long)sizeof(((MPBC_STRUCT *)0)->name)},
#define MPBC_FIELD_A(type, name, count) MPBC_FIELD_S(type, name)
#define MPBC_STRUCT mpbc_ctx
static const mpbc_field CTX_FIELDS[] = {MPBC_CTX_FIELDS(MPBC_FIELD_S, MPBC_FIELD_A){0, 0, 0, 0}};
#undef MPBC_STRUCT
#define MPBC_STRUCT mpbc_act
static const mpbc_field ACT_FIELDS[] = {MPBC_ACT_FIELDS(MPBC_FIELD_S, MPBC_FIELD_A){0, 0, 0, 0}};
#undef MPBC_STRUCT
#define MPBC_STRUCT mpbc_faults
static const mpbc_field FAULTS_FIELDS[] = {
    MPBC_FAULTS_FIELDS(MPBC_FIELD_S, MPBC_FIELD_A){0, 0, 0, 0}};
#undef MPBC_STRUCT

const mpbc_field *mpbc_layout(int which) {
  switch (which) {
    case MPBC_LAYOUT_CTX: return CTX_FIELDS;
    case MPBC_LAYOUT_ACT: return ACT_FIELDS;
    case MPBC_LAYOUT_FAULTS: return FAULTS_FIELDS;
    default: return 0;
  }
}

#define MPBC_ENUM_ENTRY(cname, value, pyname) {#pyname, (long)(cname)},
static const mpbc_enum_member STATUS_MEMBERS[] = {MPBC_STATUS_LIST(MPBC_ENUM_ENTRY){0, 0}};
static const mpbc_enum_member THRUSTER_MEMBERS[] = {MPBC_THRUSTER_LIST(MPBC_ENUM_ENTRY){0, 0}};
static const mpbc_enum_member FAULT_MEMBERS[] = {MPBC_FAULT_LIST(MPBC_ENUM_ENTRY){0, 0}};
static const mpbc_enum_member CONTROLLER_MEMBERS[] = {
    MPBC_CONTROLLER_LIST(MPBC_ENUM_ENTRY){0, 0}};

const mpbc_enum_member *mpbc_enum(int which) {
  switch (which) {
    case MPBC_ENUM_STATUS: return STATUS_MEMBERS;
    case MPBC_ENUM_THRUSTER: return THRUSTER_MEMBERS;
    case MPBC_ENUM_FAULT: return FAULT_MEMBERS;
    case MPBC_ENUM_CONTROLLER: return CONTROLLER_MEMBERS;
    default: return 0;
  }
}

#define MPBC_CONSTANT_ENTRY(pyname, value) {#pyname, (double)(value)},
static const mpbc_constant CONSTANTS[] = {MPBC_CONSTANT_LIST(MPBC_CONSTANT_ENTRY){0, 0.0}};

const mpbc_constant *mpbc_constants(void) { return CONSTANTS; }

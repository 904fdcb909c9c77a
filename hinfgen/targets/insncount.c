/*
 * insncount.c -- a QEMU TCG plugin that counts the guest instructions executed between markers.
 *
 * Built by hinfgen (hinfgen/targets/budget.py) as a shared object and loaded with
 *   qemu-system-arm ... -plugin ./insncount.so,marker=0x1234,out=counts.txt
 * Every instruction executed adds one to a counter (an inline add per instruction, so a sequence
 * cut short by an interrupt counts exactly what ran). Each time the instruction at the guest
 * address `marker` executes, the counter's value is recorded; at exit the values are written to
 * `out`, one per line. The difference of two consecutive values is the number of instructions
 * from the first marker (included) to the second (excluded).
 *
 * Debian ships QEMU's plugin interface without <qemu-plugin.h>: the few functions used are
 * declared here as documented for QEMU 7.2 (docs/devel/tcg-plugins.rst, API version 1).
 */
#include <inttypes.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef uint64_t qemu_plugin_id_t;
typedef struct qemu_info_t qemu_info_t;
struct qemu_plugin_tb;
struct qemu_plugin_insn;

enum qemu_plugin_cb_flags { QEMU_PLUGIN_CB_NO_REGS, QEMU_PLUGIN_CB_R_REGS, QEMU_PLUGIN_CB_RW_REGS };
enum qemu_plugin_op { QEMU_PLUGIN_INLINE_ADD_U64 };

typedef void (*qemu_plugin_vcpu_tb_trans_cb_t)(qemu_plugin_id_t id, struct qemu_plugin_tb *tb);
typedef void (*qemu_plugin_vcpu_udata_cb_t)(unsigned int vcpu_index, void *userdata);
typedef void (*qemu_plugin_udata_cb_t)(qemu_plugin_id_t id, void *userdata);

void qemu_plugin_register_vcpu_tb_trans_cb(qemu_plugin_id_t id, qemu_plugin_vcpu_tb_trans_cb_t cb);
size_t qemu_plugin_tb_n_insns(const struct qemu_plugin_tb *tb);
struct qemu_plugin_insn *qemu_plugin_tb_get_insn(const struct qemu_plugin_tb *tb, size_t idx);
uint64_t qemu_plugin_insn_vaddr(const struct qemu_plugin_insn *insn);
void qemu_plugin_register_vcpu_insn_exec_inline(struct qemu_plugin_insn *insn, enum qemu_plugin_op op,
                                                void *ptr, uint64_t imm);
void qemu_plugin_register_vcpu_insn_exec_cb(struct qemu_plugin_insn *insn, qemu_plugin_vcpu_udata_cb_t cb,
                                            enum qemu_plugin_cb_flags flags, void *userdata);
void qemu_plugin_register_atexit_cb(qemu_plugin_id_t id, qemu_plugin_udata_cb_t cb, void *userdata);

__attribute__((visibility("default"))) int qemu_plugin_version = 1;

static uint64_t executed;  /* one vCPU: the Cortex-M boards have one */
static uint64_t marker_address;
static uint64_t *marks;
static size_t mark_count, mark_capacity;
static char out_path[4096];

static void on_marker(unsigned int vcpu_index, void *userdata)
{
    (void)vcpu_index;
    (void)userdata;
    if (mark_count == mark_capacity) {
        size_t capacity = mark_capacity ? 2 * mark_capacity : 1024;
        uint64_t *grown = realloc(marks, capacity * sizeof *grown);
        if (grown == NULL) {
            return;  /* the missing marks show as a short file */
        }
        marks = grown;
        mark_capacity = capacity;
    }
    marks[mark_count++] = executed;
}

static void on_translate(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    size_t i, n = qemu_plugin_tb_n_insns(tb);
    (void)id;
    for (i = 0; i < n; ++i) {
        struct qemu_plugin_insn *insn = qemu_plugin_tb_get_insn(tb, i);
        qemu_plugin_register_vcpu_insn_exec_inline(insn, QEMU_PLUGIN_INLINE_ADD_U64, &executed, 1);
        if (qemu_plugin_insn_vaddr(insn) == marker_address) {
            qemu_plugin_register_vcpu_insn_exec_cb(insn, on_marker, QEMU_PLUGIN_CB_NO_REGS, NULL);
        }
    }
}

static void on_plugin_exit(qemu_plugin_id_t id, void *userdata)
{
    size_t i;
    FILE *f = fopen(out_path, "w");
    (void)id;
    (void)userdata;
    if (f == NULL) {
        return;
    }
    for (i = 0; i < mark_count; ++i) {
        fprintf(f, "%" PRIu64 "\n", marks[i]);
    }
    fprintf(f, "total %" PRIu64 "\n", executed);
    fclose(f);
}

__attribute__((visibility("default")))
int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info, int argc, char **argv)
{
    int i, have_marker = 0;
    (void)info;
    for (i = 0; i < argc; ++i) {
        if (strncmp(argv[i], "marker=", 7) == 0) {
            marker_address = strtoull(argv[i] + 7, NULL, 0) & ~(uint64_t)1;  /* a Thumb address's bit 0 */
            have_marker = 1;
        } else if (strncmp(argv[i], "out=", 4) == 0 && strlen(argv[i] + 4) < sizeof out_path) {
            strcpy(out_path, argv[i] + 4);
        } else {
            fprintf(stderr, "insncount: unknown argument %s (allowed: marker=ADDRESS, out=FILE)\n", argv[i]);
            return -1;
        }
    }
    if (!have_marker || out_path[0] == '\0') {
        fprintf(stderr, "insncount: needs marker=ADDRESS and out=FILE\n");
        return -1;
    }
    qemu_plugin_register_vcpu_tb_trans_cb(id, on_translate);
    qemu_plugin_register_atexit_cb(id, on_plugin_exit, NULL);
    return 0;
}

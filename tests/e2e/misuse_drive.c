/* A C driver on the driver-host library that misuses it as FLEXHIL_MISUSE says, for
 * tests/e2e/certificate.rs: each misuse must be refused or named, never published as good. */
#include "flexhil_driver.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>

static const char *misuse = "";
static int is(const char *m) { return strcmp(misuse, m) == 0; }

static int activate(void *u) { (void)u; return 0; }
static void hold(void *u) { (void)u; }
static int write_tau(void *u, const double tau[2], uint32_t outcome, flexhil_fault_t *f) {
    (void)u; (void)tau; (void)outcome; (void)f;
    return 0;
}
static int read_m(void *u, flexhil_measurement_t *m, flexhil_fault_t *f) {
    (void)u;
    m->theta_rad[0] = 0.4; m->theta_rad[1] = 1.0;
    flexhil_cycle_t c;
    flexhil_current_cycle(&c);
    if (is("nan") && c.seq > 100) m->theta_rad[0] = NAN;
    if (is("huge") && c.seq > 100) m->theta_rad[1] = 1e9;
    if (is("status")) m->status = 0xffffffffu;
    if (is("slow")) flexhil_sleep_until_ns(flexhil_now_ns() + 3000000u); /* 3 periods */
    if (is("badcode") && c.seq == 100) {
        f->code = 0xdeadbeefu;
        return 1;
    }
    return 0;
}
static uint64_t wait_cycle(void *u, uint64_t deadline_ns) {
    (void)u;
    if (is("wait0")) return 0;
    if (is("waitnow")) return deadline_ns; /* without sleeping */
    flexhil_sleep_until_ns(deadline_ns);
    return flexhil_now_ns();
}
static int inject(void *u, const flexhil_fault_t *f) { (void)u; (void)f; return 1; /* never does */ }
static int configure(void *u, const flexhil_settings_t *s) {
    (void)u; (void)s;
    int n = 0;
    const char *const *a = flexhil_driver_args(&n);
    fprintf(stderr, "misuse-drive: %d own arguments:", n);
    for (int i = 0; i < n; i++) fprintf(stderr, " %s", a[i]);
    fprintf(stderr, "\n");
    return 0;
}

int main(int argc, char **argv) {
    const char *m = getenv("FLEXHIL_MISUSE");
    misuse = m ? m : "";
    flexhil_drive_ops_t ops;
    memset(&ops, 0, sizeof ops);
    ops.abi_version = FLEXHIL_DRIVER_ABI_VERSION;
    ops.name = "misuse-drive";
    ops.configure = configure;
    ops.activate = activate;
    ops.write = write_tau;
    ops.read = read_m;
    ops.hold = hold;
    ops.safe_stop = hold;
    ops.wait_next_cycle = wait_cycle;
    ops.inject_fault = inject;
    if (is("flags")) ops.flags = 4;
    if (is("nullargv")) return flexhil_run_driver(argc, NULL, &ops);
    int rc = flexhil_run_driver(argc, argv, &ops);
    if (is("twice")) return flexhil_run_driver(argc, argv, &ops);
    return rc;
}

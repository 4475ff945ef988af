/* Run the exported cantilever controller K_Y (float64) on a recorded error signal:
 * one error sample (µm) per line in, one command (µm, before PI^-1) per line out.
 *   piezokit export examples/export/ky.json --target c --format float64 --out build/ky
 *   cc -std=c99 -O2 -Ibuild/ky examples/export/main.c build/ky/ky.c -o ky_run
 *   ./ky_run examples/export/error_record.txt > commands.txt
 */
#include <stdio.h>
#include "ky.h"

int main(int argc, char **argv)
{
    FILE *f = argc > 1 ? fopen(argv[1], "r") : stdin;
    ky_state s;
    ky_input in;
    ky_output out;
    if (f == NULL) {
        perror(argv[1]);
        return 1;
    }
    ky_init(&s);
    while (fscanf(f, "%lf", &in.u[0]) == 1) {
        ky_step(&s, &in, &out);
        printf("%.17g\n", out.y[0]);
    }
    return 0;
}

"""Print the validation table: closed-form cases and the independent scipy
implementation against maglev-jax (a wrapper over maglev_jax.validation.checks)."""

import time

from maglev_jax.validation.checks import validation_rows


def main():
    t0 = time.perf_counter()
    rows = validation_rows()
    print("| case | expected | maglev-jax | rel. error |")
    print("|---|---|---|---|")
    for case, exact, got, err in rows:
        print(f"| {case} | {exact:.6g} | {got:.6g} | {err:.1e} |")
    print(f"\n({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()

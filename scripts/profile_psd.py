"""Draw guideway profiles from the [roughness] PSD and plot them against the target
(like the paper's Figs. 14-15).

    python scripts/profile_psd.py [--params FILE] [--realizations 8] [--length 1000] [--out FIG.png]
"""

import argparse

import jax
import jax.numpy as jnp
import numpy as np

import maglev_jax as mj
from maglev_jax.io.plots import plot_profile_psd


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", help="TOML parameter file")
    ap.add_argument("--realizations", type=int, default=8)
    ap.add_argument("--length", type=float, default=1000.0, help="m of track per profile")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="profile_psd.png")
    a = ap.parse_args()
    cfg = mj.load_config(a.params)
    psd = cfg.psd()
    if psd is None:
        raise SystemExit("maglev-jax: error: roughness.model = 'smooth' has no spectrum to draw")
    dx = float(psd.wavelength_min) / 10
    x = np.arange(0.0, a.length, dx)
    keys = jax.vmap(lambda r: jax.random.fold_in(jax.random.PRNGKey(a.seed), r))(jnp.arange(a.realizations))
    if isinstance(psd, mj.FilterPSD):
        profiles = jax.vmap(lambda k: mj.filter_profile(k, psd, 0.0, a.length, dx))(keys)
    else:
        profiles = jax.vmap(lambda k: mj.sample_profile(mj.spectral_profile(k, psd, length=a.length), 0.0,
                                                        a.length, dx))(keys)
    h = np.asarray(jax.vmap(lambda p: p(jnp.asarray(x))[0])(profiles))
    print(plot_profile_psd(x, h, psd, a.out, n_realizations_label=f"{a.realizations} realizations"))


if __name__ == "__main__":
    main()

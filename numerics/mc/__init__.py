"""Monte Carlo of force-chain splitting: scenes, engines, tallies, runs."""

"""skidder.bridge: the MuJoCo twin, the glue between analytic/ and viz/, and the CLI."""

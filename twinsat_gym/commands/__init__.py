"""Front-end subcommands of the physics layer (``twinsat simulate``, ``twinsat stability``)."""

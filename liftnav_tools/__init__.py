"""LiftNav's tools on top of the contract (`liftnav`): the `liftnav` command, the local stack, the
simulator, the dataset readers, play and record. No service imports them; a service's image
holds none of them."""

# preset=long with algo=maddpg: MADDPG's settings are those of conf/algo/maddpg.yaml; the preset
# changes the collection only (conf/preset/long.yaml).
preset: long

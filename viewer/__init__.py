"""Browser viewer of pus6 runs, built on viser (``pus6 view``, ``pus6 run --view``, ``pus6 meshes``).

It depends on pus6 and plugs its commands into the ``pus6`` command line through the entry
point group ``pus6.cli`` (:mod:`pus6.cli.plugins`); pus6 never imports it. Modules, one job each:

* :mod:`viewer.cli` – the commands (``view``, ``meshes``, ``run --view``) and ``python -m viewer``;
* :mod:`viewer.app` – the running viewer: server, scene, GUI panel and player tied together;
* :mod:`viewer.serve` – opening results folders: serve them, or write an export or a video;
* :mod:`viewer.server` – starting and stopping a viser server quietly;
* :mod:`viewer.scene` – the 3D scene: meshes, ghost of the desired pose, trails, error overlay;
* :mod:`viewer.panels` – the GUI: timeline and readout, uPlot charts, camera presets;
* :mod:`viewer.compare` – comparing runs: the timeline's run, common samples, one error scale,
  the difference run k − run 1;
* :mod:`viewer.player` – the playback clock (play/pause, seek, speed, loop) on its own thread;
* :mod:`viewer.recording` – the samples shown (from a results folder, or growing in a live run);
* :mod:`viewer.bodies` – body names and frames, and their poses from pus6's kinematics;
* :mod:`viewer.overlay` – error scales, the error colour map and readout formatting;
* :mod:`viewer.decimate` – peak-preserving decimation for display;
* :mod:`viewer.manifest` – mesh manifests and reading mesh files (any unit, any placement);
* :mod:`viewer.meshgen` – meshes generated from the mechanism parameters;
* :mod:`viewer.export` – standalone HTML recordings;
* :mod:`viewer.live` – live streaming of ``pus6 run``;
* :mod:`viewer.errors` – the errors it raises.
"""

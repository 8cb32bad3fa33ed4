"""Plan files: the loader (`load_plan`, any format by extension, with sub-plans), plan files on
disk (`files`), PNML (`pnml`, over `xmltree`), the YAML plan language (`yamlplan`) and
PNPgen's text plans (`textplan`, `textsyntax`). Every reader gives a `pnpy.core.plan.Plan`."""

"""Run a SPlisHSPlasH scene without GUI (pysplishsplash's own console script always opens the imgui GUI)."""
import sys
import pysplishsplash as sph

scene, out, stop = sys.argv[1], sys.argv[2], float(sys.argv[3])
base = sph.Exec.SimulatorBase()
base.init(sceneFile=scene, outputDir=out, useGui=False, initialPause=False, stopAt=stop, useCache=False)
base.run()

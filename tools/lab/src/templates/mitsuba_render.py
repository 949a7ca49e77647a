import sys, mitsuba as mi
mi.set_variant('scalar_rgb')
mi.util.write_bitmap(sys.argv[2], mi.render(mi.load_file(sys.argv[1]), seed=int(sys.argv[3]), spp=int(sys.argv[4])))

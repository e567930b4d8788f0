rowfeed_test(test_rig rowfeed_rig)

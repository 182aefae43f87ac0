<?xml version="1.0"?>
<opencv_storage>
<cascade type_id="opencv-cascade-classifier"><stageType>BOOST</stageType>
  <featureType>LBP</featureType>
  <height>24</height>
  <width>24</width>
  <stageParams>
    <boostType>GAB</boostType>
    <maxWeakCount>2</maxWeakCount></stageParams>
  <featureParams>
    <maxCatCount>256</maxCatCount>
    <featSize>1</featSize></featureParams>
  <stageNum>2</stageNum>
  <stages>
    <!-- stage 0 -->
    <_>
      <maxWeakCount>2</maxWeakCount>
      <stageThreshold>-0.75</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 0 -16385 -1 -268435457 -1 -1 -1 -1 -4097</internalNodes>
          <leafValues>
            -0.625 0.5</leafValues></_>
        <_>
          <internalNodes>
            0 -1 1 -1 -65 -1 -1 1073741823 -1 -1 -1</internalNodes>
          <leafValues>
            -0.5 0.375</leafValues></_></weakClassifiers></_>
    <!-- stage 1 -->
    <_>
      <maxWeakCount>1</maxWeakCount>
      <stageThreshold>-0.25</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 2 -1 -1 -1 -2049 -1 -1 -1 -33</internalNodes>
          <leafValues>
            -0.75 0.25</leafValues></_></weakClassifiers></_></stages>
  <features>
    <_>
      <rect>
        0 0 8 8</rect></_>
    <_>
      <rect>
        4 2 5 6</rect></_>
    <_>
      <rect>
        9 12 3 4</rect></_></features></cascade>
</opencv_storage>

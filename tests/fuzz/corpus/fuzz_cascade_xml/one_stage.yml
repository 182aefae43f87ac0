%YAML:1.0
---
cascade:
   stageType: BOOST
   featureType: LBP
   height: 20
   width: 20
   featureParams:
      maxCatCount: 256
   stageNum: 1
   stages:
      -
         maxWeakCount: 1
         stageThreshold: -0.5
         weakClassifiers:
            -
               internalNodes: [ 0, -1, 0, -1, -1, -1, -513, -1, -1, -1, -1 ]
               leafValues: [ -0.5, 0.5 ]
   features:
      -
         rect: [ 1, 1, 6, 6 ]

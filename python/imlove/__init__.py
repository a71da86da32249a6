"""imlove: PyTorch implementation, training and ONNX export of ImLoveNet.

ImLoveNet: Chen et al., "ImLoveNet: Misaligned Image-supported Registration
Network for Low-overlap Point Cloud Pairs", SIGGRAPH 2022.

Where each concept lives:
  configuration (model / inference / loss / optim / augment)   config.Config
  triplets, training draws, augmentation                        data
  packed triplets (the copy that travels to a GPU machine)      pack (CLI), packed (the file format)
  PointNet++ index tensors (FPS, kNN, normals, colours)         indices
  2D encoder (EfficientNet-Lite0 + pyramid + mimic head)        model.ImageEncoder
  3D encoder (PointNet++)                                       model.PointEncoder
  fusion (Eq. 1) + frustum head = stage 1                       model.Fusion
  overlap module (cross fusion, overlap heads, descriptors)     model.OverlapModule
    = stage 2, and the after-registration head
  one direction: stage 2, soft correspondences, weighted Kabsch model.ImLoveNet.forward (training)
                                                                infer.register_direction (inference)
  the stage outputs                                             stages (FrustumSelection, OverlapStage,
                                                                SoftCorrespondences, KabschStep, ...)
  both directions and the choice between them                   infer.register
  losses L_F, L_C, L_T2, matching, L_A, the total               losses (MimicLoss, ClassificationLoss,
                                                                PoseLoss, MatchingLoss, AlignedOverlapLoss,
                                                                ImLoveLoss; forward_loss)
  Kabsch, selection rule, metrics                               geometry
  validation metrics                                            validation
  training loop                                                 train (load, train_epoch, select, save)
  ONNX graphs, manifest.json, parity fixture                    export
  evaluation and model card CLIs                                evaluate, card (from experiments/<model>/)
"""

__version__ = "0.1.0"
